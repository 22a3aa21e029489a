#!/bin/sh
# A CI job for a project's pictures: render the manifest, compare every output with its
# golden, and leave a JUnit report for the CI's test view and an HTML report to keep as an
# artifact. Exit status 1 when a picture differs or is missing (or a render failed).
#
#   MANIFEST=renders.toml GOLDEN=golden REPORTS=build sh ci.sh
#
# Cache the folder $VRENDER_KERNEL_CACHE between runs (keyed by the runner's OS, the Python
# and vrender versions): the kernels are then loaded in seconds instead of compiled. They are
# compiled for x86-64-v3, so any runner with AVX2 loads them.
set -eu

MANIFEST=${MANIFEST:-renders.toml}
GOLDEN=${GOLDEN:-golden}
REPORTS=${REPORTS:-build}
VRENDER_KERNEL_CACHE=${VRENDER_KERNEL_CACHE:-$PWD/.cache/vrender-kernels}
export VRENDER_KERNEL_CACHE

mkdir -p "$REPORTS" "$VRENDER_KERNEL_CACHE"
# compiles every kernel into the cache once; with the cache restored, loads them
render warmup
status=0
render batch "$MANIFEST" --check "$GOLDEN" --junit "$REPORTS/junit.xml" \
    --check-report "$REPORTS/golden-report.html" || status=$?
echo "ci: JUnit report $REPORTS/junit.xml, golden report $REPORTS/golden-report.html"
exit $status
