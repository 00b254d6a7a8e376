# CI on GitHub Actions: build the image of docker/Dockerfile (Ubuntu 20.04, ROS Noetic,
# 'make setup') and run the whole suite in it with 'make test'. Nothing runs on the
# runner itself but Docker. Checked by test/unit/test_deploy_files.py.
name: CI

on:
  push:
    branches: [main]
  pull_request:
  workflow_dispatch:

permissions:
  contents: read

concurrency:
  group: ci-${{ github.ref }}
  cancel-in-progress: true

jobs:
  test:
    name: make test in docker/Dockerfile
    runs-on: ubuntu-24.04
    timeout-minutes: 60
    steps:
      - name: Check out
        uses: actions/checkout@v4
      - name: Build the image
        run: docker build -f docker/Dockerfile -t airground_formation:ci .
      - name: Run make test in the image
        run: docker run --rm airground_formation:ci make test
