#!/usr/bin/env bash
# Creates .venv-tsid with the TSID peer of the WBC benchmark. TSID 1.10's wheel needs libtsid,
# which PyPI offers only as an sdist that fetches build files from GitHub (not reachable here),
# so this uses TSID 1.7.1 (self-contained C++ wheel, no Python bindings) with the Pinocchio 3.4
# it was built against (libtsid links libpinocchio_*.so.3.4.0).
set -euo pipefail
cd "$(dirname "$0")/../.."
[ -x .venv-tsid/bin/python ] && .venv-tsid/bin/python -c 'import pinocchio' 2>/dev/null && [ -f .venv-tsid/lib/python3*/site-packages/cmeel.prefix/lib/libtsid.so ] && exit 0
python3 -m venv .venv-tsid
.venv-tsid/bin/pip install -q --disable-pip-version-check tsid==1.7.1 pin==3.4.0 "cmeel-urdfdom<5" "cmeel-tinyxml2<11"
.venv-tsid/bin/python -c 'import pinocchio; print("tsid venv ok, pinocchio", pinocchio.__version__)'
