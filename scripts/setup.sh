#!/usr/bin/env bash
# Idempotent set-up of harvest_plan on Debian 12 / Python 3.11: system packages (apt-get),
# the virtual environment .venv/ in the repository root, and the package itself (its C++
# planning core is built by pip through scikit-build-core). Re-running it only redoes what
# changed (a stamp hashes pyproject.toml, CMakeLists.txt and src/).
set -euo pipefail
cd "$(dirname "$0")/.."

APT_PACKAGES=(libompl-dev libeigen3-dev pkg-config cmake g++ chromium clang-format)
missing=()
for p in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing system packages: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

PYTHON="${PYTHON:-python3}"
[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
stamp_now=$(cat pyproject.toml CMakeLists.txt $(find src -type f 2>/dev/null | sort) | sha256sum | cut -d' ' -f1)
stamp_file=.venv/.harvest_plan_setup
if [ -f "$stamp_file" ] && [ "$(cat "$stamp_file")" = "$stamp_now" ] \
   && .venv/bin/python -c "import harvest_plan._core" 2>/dev/null; then
  echo "setup: up to date"
  exit 0
fi
.venv/bin/python -m pip install -q --upgrade pip
# Build requirements first: the project is installed without build isolation so that its
# C++ core compiles against the very Pinocchio/Coal it will run with.
.venv/bin/python -m pip install -q "scikit-build-core>=0.10" "nanobind>=2.4" "pin==4.1.0" \
  "coal==3.0.3" cmeel-urdfdom-headers
.venv/bin/python -m pip install -q "torch==2.13.0"
.venv/bin/python -m pip install -q --no-build-isolation -e ".[perception,bench,test,dev,ray]"
echo "$stamp_now" > "$stamp_file"
echo "setup: done"
