# A container for sharded sweeps on a cluster: the workspace built on Ubuntu 24.04 with apt's ROS 2 Jazzy,
# as a user with apt ROS builds it (docs/sweeps-at-scale.md). Build from the repository root:
#   docker build -f deploy/Dockerfile -t fovppso-swarm .
# Apptainer/Singularity: apptainer build fovppso-swarm.sif docker-daemon://fovppso-swarm:latest
FROM ros:jazzy-ros-base

ENV DEBIAN_FRONTEND=noninteractive PYTHONUNBUFFERED=1
WORKDIR /ws
COPY . /ws
# The packages' dependencies from their package.xml (rosdep), then the three that apt does not ship, at the
# versions requirements.txt pins.
RUN apt-get update \
    && rosdep update --rosdistro jazzy \
    && rosdep install --from-paths src --ignore-src -y --rosdistro jazzy \
    && apt-get install -y --no-install-recommends git python3-pip ros-jazzy-rosbag2-py \
    && pip3 install --no-cache-dir --break-system-packages \
        $(grep -E '^(cma|rosbags|foxglove-sdk)==' requirements.txt) \
    && rm -rf /var/lib/apt/lists/*
RUN . /opt/ros/jazzy/setup.sh && colcon build --event-handlers console_direct-

# Each job runs `swarm-sweep ARGS`: the sweep module in the built workspace (run and launcher as subprocesses).
ENTRYPOINT ["/ws/deploy/entrypoint.sh"]
