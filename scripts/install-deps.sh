#!/usr/bin/env bash
# Installs the Debian packages sextant needs (Debian 12). Safe to run again: it only
# calls apt-get when something is missing.
set -euo pipefail
pkgs=(build-essential cmake ninja-build pkg-config libyaml-cpp-dev libcli11-dev nlohmann-json3-dev
      libeigen3-dev libgtest-dev libhdf5-dev libnlopt-dev python3 python3-numpy python3-matplotlib python3-h5py
      python3-pandas pybind11-dev python3-pytest libopenmpi-dev openmpi-bin clang-14 libclang-rt-14-dev libomp-14-dev
      python3-venv python3-pip python3-setuptools python3-wheel python3-tqdm python3-tango
      python3-sphinx python3-myst-parser python3-nbsphinx jupyter-nbconvert python3-ipykernel python3-nbformat
      python3-numpydoc python3-pydata-sphinx-theme libjs-mathjax
      qemu-user)  # qemu-user: the ctest `levels` runs the launcher on emulated older CPUs
missing=()
for p in "${pkgs[@]}"; do dpkg -s "$p" > /dev/null 2>&1 || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO=sudo
  echo "installing: ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" > /dev/null
fi
