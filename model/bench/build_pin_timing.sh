#!/usr/bin/env bash
# Builds the Pinocchio C++ peer timing program against the pin wheel in the test venv.
# usage: build_pin_timing.sh OUT_BINARY URDF   (uses DRACO_PYTHON or <workspace>/.venv/bin/python)
# Writes OUT_BINARY and OUT_BINARY.model.bin (the URDF loaded by Pinocchio with a free-flyer,
# serialized, since the wheel ships no urdfdom headers for a C++ URDF parse).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
py="${DRACO_PYTHON:-$here/../../.venv/bin/python}"
prefix="$("$py" -c 'import cmeel, os; print(os.path.join(os.path.dirname(cmeel.__path__[0]), "cmeel.prefix"))')"
[ -d /usr/include/eigen3 ] || { echo "libeigen3-dev is needed (apt-get install libeigen3-dev)" >&2; exit 1; }
g++ -std=c++17 -O3 -DNDEBUG \
  -DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION \
  -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS \
  -I"$prefix/include" -I/usr/include/eigen3 \
  "$here/pin_timing.cpp" -o "$1" \
  -L"$prefix/lib" -Wl,-rpath,"$prefix/lib" -lpinocchio_default -lboost_serialization
"$py" -c "import pinocchio as pin, sys; pin.buildModelFromUrdf(sys.argv[1], pin.JointModelFreeFlyer()).saveToBinary(sys.argv[2])" "$2" "$1.model.bin"
echo "built $1"
