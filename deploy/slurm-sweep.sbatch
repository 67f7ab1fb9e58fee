#!/usr/bin/env bash
# A sharded closed-loop sweep as a Slurm array job: 10 shares, each one task with 2 CPUs.
#   sbatch deploy/slurm-sweep.sbatch            (then, when all are done: the merge line at the bottom)
#SBATCH --job-name=swarm-sweep
#SBATCH --array=0-9
#SBATCH --cpus-per-task=2
#SBATCH --time=12:00:00
#SBATCH --output=sweeps/s2-1000/slurm-%A_%a.log
set -euo pipefail
# Shares of one node get distinct ROS_DOMAIN_IDs from their index (base + I x jobs, wrapped into base..101);
# localhost discovery keeps shares on different nodes apart anyway.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
apptainer run fovppso-swarm.sif \
    --scenario config/scenario2.yaml --algorithms pso,vppso,fovppso --seeds 1000 --jobs 2 \
    --safety-filter on --allow-infeasible --shard env --resume \
    --out "sweeps/s2-1000/share-${SLURM_ARRAY_TASK_ID}"
# After the array:  apptainer run fovppso-swarm.sif --merge sweeps/s2-1000/share-* --out sweeps/s2-1000/merged
