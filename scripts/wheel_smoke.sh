#!/usr/bin/env bash
# Wheel smoke test: build harvest_plan's wheel, install it into a fresh virtual environment
# (a real install: pip resolves every dependency from the package index, reusing its cache),
# then run the command line from a temporary folder outside the checkout, so that nothing can
# come from the source tree: the compiled core, the URDF/SRDF, the capsule caches and the
# detector weights must all be inside the wheel.
#
#   bash scripts/wheel_smoke.sh              # uses .venv/bin/python to build
#   PYTHON=python3.11 bash scripts/wheel_smoke.sh
#   KEEP=1 bash scripts/wheel_smoke.sh       # keep the temp folder (printed at the end)
#   EXTRAS=perception bash scripts/wheel_smoke.sh   # extras installed with the wheel (default)
#
# The build runs without build isolation (like scripts/setup.sh) so the core compiles against
# the same Pinocchio/Coal the build environment has; the build requirements must be installed
# there (scripts/setup.sh does it).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
PY="${PYTHON:-$ROOT/.venv/bin/python}"
EXTRAS="${EXTRAS-perception}"
T=$(mktemp -d "${TMPDIR:-/tmp}/hp_wheel_smoke.XXXXXX")
if [ -z "${KEEP:-}" ]; then trap 'rm -rf "$T"' EXIT; fi
t_start=$(date +%s)
step() { echo "wheel_smoke: [$(( $(date +%s) - t_start )) s] $*"; }

step "building the wheel into $T/dist"
"$PY" -m pip wheel "$ROOT" -w "$T/dist" --no-build-isolation --no-deps -q
WHEEL=$(ls "$T"/dist/harvest_plan-*.whl)
step "wheel: $(basename "$WHEEL") ($(du -k "$WHEEL" | cut -f1) KiB)"

# What must ship inside: the compiled core, its stub, the robot description, the capsule caches
# and the default detector weights.
"$PY" - "$WHEEL" <<'EOF'
import sys, zipfile
names = zipfile.ZipFile(sys.argv[1]).namelist()
need = {
    "compiled core": lambda n: n.startswith("harvest_plan/_core/_ext") and n.endswith(".so"),
    "URDF": lambda n: n == "harvest_plan/_data/urdf/dual_arm.urdf",
    "SRDF": lambda n: n == "harvest_plan/_data/urdf/dual_arm.srdf",
    "capsule caches": lambda n: n.startswith("harvest_plan/_data/urdf/capsules/") and n.endswith(".json"),
    "SSD weights": lambda n: n == "perception/weights/ssd_fruit.pt",
}
missing = [what for what, ok in need.items() if not any(ok(n) for n in names)]
if missing:
    sys.exit(f"wheel_smoke: the wheel lacks: {', '.join(missing)}")
print("wheel_smoke: the wheel holds the core, URDF/SRDF, capsule caches and SSD weights")
EOF

BASE_PY=$("$PY" -c 'import sys; print(getattr(sys, "_base_executable", sys.executable))')
step "fresh venv from $BASE_PY"
"$BASE_PY" -m venv "$T/venv"
SPEC="$WHEEL"
[ -n "$EXTRAS" ] && SPEC="harvest_plan[$EXTRAS] @ file://$WHEEL"
step "pip install $SPEC (dependencies from the index; wheel folder as --find-links)"
# (pip's notes about index folders this machine's pip configuration names but lacks are dropped)
"$T/venv/bin/python" -m pip install -q --find-links "$T/dist" "$SPEC" \
  2> >(grep -v "is ignored: it is neither a file nor a directory" >&2)

mkdir -p "$T/cwd"
cd "$T/cwd"
HP="$T/venv/bin/harvest-plan"
step "installed package: $("$T/venv/bin/python" -c 'import harvest_plan, harvest_plan._core; print(harvest_plan.__file__)')"
case "$("$T/venv/bin/python" -c 'import harvest_plan; print(harvest_plan.__file__)')" in
  "$ROOT"*) echo "wheel_smoke: harvest_plan was imported from the checkout" >&2; exit 1 ;;
esac
step "harvest-plan demo --no-preview --max-targets 2"
"$HP" demo --no-preview --max-targets 2 --out "$T/demo" --no-progress
"$T/venv/bin/python" - "$T/demo/report.json" <<'EOF'
import json, sys
r = json.load(open(sys.argv[1]))
if r["n_targets"] != 2 or r["n_harvested"] < 1 or r["n_contacts"] != 0:
    sys.exit(f"wheel_smoke: demo picked {r['n_harvested']} of {r['n_targets']} targets "
             f"with {r['n_contacts']} contacts; expected 2 targets, at least 1 picked, none")
print(f"wheel_smoke: demo picked {r['n_harvested']} of {r['n_targets']} targets, 0 contacts")
EOF
step "harvest-plan bench (standard, 2 problems, TRRT)"
"$HP" bench --problems standard --n-problems 2 --runs 1 --planners TRRT --no-db --no-plots \
  --quiet --out "$T/bench"
test -s "$T/bench/table.md"
step "harvest-plan plan --help"
"$HP" plan --help > /dev/null
step "passed"
[ -n "${KEEP:-}" ] && echo "wheel_smoke: kept $T"
exit 0
