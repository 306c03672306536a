#!/usr/bin/env bash
# Interference gate for a CI pipeline: install hd_cad, check a design, keep the JUnit file,
# fail the build when any wave-generator angle or axial section interferes.
#
#   examples/ci/check.sh [DESIGN.toml] [OUT_DIR]
#
# DESIGN defaults to the packaged paper design (templates/designs/paper_case.toml),
# OUT_DIR to hd_cad_check. Environment:
#   HD_CAD_SOURCE        what pip installs (default: this repository; or a git URL, a wheel)
#   HD_CAD_SKIP_INSTALL  set to 1 when hd-cad is already installed
#   HD_CAD_PARTS         a folder of STEP files from `hd-cad build` to check instead of
#                        building the parts anew (the files that will be machined)
# Exit code: 0 no interference, 1 interference (see OUT_DIR/junit.xml), 2 bad input.
set -uo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
design="${1:-$repo/templates/designs/paper_case.toml}"
out="${2:-hd_cad_check}"

if [ "${HD_CAD_SKIP_INSTALL:-0}" != "1" ]; then
    python3 -m pip install --quiet --disable-pip-version-check "${HD_CAD_SOURCE:-$repo}" || exit 2
fi

args=(check "$design" --out "$out")
if [ -n "${HD_CAD_PARTS:-}" ]; then
    args+=(--parts "$HD_CAD_PARTS")
fi
MPLBACKEND=Agg hd-cad "${args[@]}"
rc=$?
if [ -f "$out/junit.xml" ]; then
    echo "JUnit report: $out/junit.xml (check.json and plots beside it)"
fi
case $rc in
    0) echo "hd-cad check: no interference" ;;
    1) echo "hd-cad check: INTERFERENCE - failing the build" >&2 ;;
    *) echo "hd-cad check: bad input (exit $rc)" >&2 ;;
esac
exit $rc
