# A sharded closed-loop sweep as a Kubernetes Indexed Job: 10 shares (completions), 4 at a time.
#   kubectl apply -f deploy/k8s-sweep-job.yaml
# Every pod writes its share to the shared volume; when the Job is complete, merge them (the last line).
apiVersion: batch/v1
kind: Job
metadata:
  name: swarm-sweep
spec:
  completionMode: Indexed
  completions: 10
  parallelism: 4
  backoffLimit: 20
  template:
    spec:
      restartPolicy: OnFailure  # a restarted share resumes: --resume reads back its finished runs
      containers:
        - name: sweep
          image: fovppso-swarm:latest
          env:
            - name: SWARM_SHARD_COUNT  # = completions; the index comes from JOB_COMPLETION_INDEX
              value: "10"
            - name: ROS_AUTOMATIC_DISCOVERY_RANGE
              value: LOCALHOST
          command: ["/bin/bash", "-c"]
          args:
            - >-
              exec /ws/deploy/entrypoint.sh --scenario config/scenario2.yaml
              --algorithms pso,vppso,fovppso --seeds 1000 --jobs 2 --safety-filter on --allow-infeasible
              --shard env --resume --out /sweeps/s2-1000/share-${JOB_COMPLETION_INDEX}
          resources:
            requests: {cpu: "2", memory: 4Gi}
          volumeMounts:
            - {name: sweeps, mountPath: /sweeps}
      volumes:
        - name: sweeps
          persistentVolumeClaim: {claimName: swarm-sweeps}
# Merge (any pod or machine with the volume):
#   /ws/deploy/entrypoint.sh --merge /sweeps/s2-1000/share-{0..9} --out /sweeps/s2-1000/merged
