#!/usr/bin/env bash
# Installs what a fresh Debian 12 machine lacks for building, running and testing the stack:
# Debian packages (LCM 1.3.1 C library, tools and Java jar, libclang for bindgen, cmake for
# Bullet, Java for lcm-spy, Eigen for the TSID peer of `draco bench wbc`) and a Python venv at
# .venv with the test oracles.
set -euo pipefail
cd "$(dirname "$0")/.."

APT_PKGS=(liblcm-dev liblcm-bin liblcm-java libjchart2d-java libglib2.0-dev pkg-config
          libclang-dev clang cmake g++ libeigen3-dev default-jdk-headless iproute2 util-linux
          python3-venv)
missing=()
for p in "${APT_PKGS[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: apt-get install ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
fi

PIP_PKGS=(lcm==1.5.3 numpy pin==4.1.0 quadprog==0.1.14 rerun-sdk==0.36.3)
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
if ! .venv/bin/python -c 'import lcm, numpy, pinocchio, quadprog, rerun' 2>/dev/null; then
  echo "setup: pip install ${PIP_PKGS[*]}"
  .venv/bin/pip install -q --disable-pip-version-check "${PIP_PKGS[@]}"
fi
echo "setup: ok"
