#!/usr/bin/env bash
# Builds the TSID C++ peer of the WBC tick benchmark against .venv-tsid (made by tsid_venv.sh).
# usage: build_tsid_tick.sh OUT_BINARY URDF   (also writes OUT_BINARY.model.bin)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
"$here/tsid_venv.sh" >&2
py="$here/../../.venv-tsid/bin/python"
prefix="$("$py" -c 'import cmeel, os; print(os.path.join(os.path.dirname(cmeel.__path__[0]), "cmeel.prefix"))')"
g++ -std=c++17 -O3 -DNDEBUG -w \
  -DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION \
  -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS \
  -I"$prefix/include" -I/usr/include/eigen3 "$here/tsid_tick.cpp" -o "$1" \
  -L"$prefix/lib" -Wl,-rpath,"$prefix/lib" -ltsid -lpinocchio_default -lpinocchio_parsers -leiquadprog -lboost_serialization
"$py" -c "import pinocchio as pin, sys; pin.buildModelFromUrdf(sys.argv[1], pin.JointModelFreeFlyer()).saveToBinary(sys.argv[2])" "$2" "$1.model.bin"
echo "built $1" >&2
