# airground_formation on Ubuntu 20.04 with ROS Noetic (Python 3.8): the same
# 'make setup' and 'make test' as on a workstation, nothing more.
#   docker build -f docker/Dockerfile -t airground_formation .
#   docker run --rm airground_formation            # make test
#   docker run --rm airground_formation make run
FROM ros:noetic-ros-base-focal

SHELL ["/bin/bash", "-o", "pipefail", "-c"]
WORKDIR /airground_formation
COPY . .
RUN make setup
CMD ["make", "test"]
