#!/bin/sh
# A CI job for a project's pictures: render the manifest, compare every output with its
# golden, and leave a JUnit report for the CI's test view and an HTML report to keep as an
# artifact. Exit status 1 when a picture differs or is missing (or a render failed).
#
#   MANIFEST=renders.toml GOLDEN=golden REPORTS=build sh ci.sh
#
# Cache the folder $NUMBA_CACHE_DIR between runs (keyed by the Python and vrender versions
# and the runner's CPU): the kernels are then loaded in seconds instead of compiled.
set -eu

MANIFEST=${MANIFEST:-renders.toml}
GOLDEN=${GOLDEN:-golden}
REPORTS=${REPORTS:-build}
NUMBA_CACHE_DIR=${NUMBA_CACHE_DIR:-$PWD/.cache/numba}
export NUMBA_CACHE_DIR

mkdir -p "$REPORTS" "$NUMBA_CACHE_DIR"
# compiles every kernel into the cache once; with the cache restored, loads them
render warmup
status=0
render batch "$MANIFEST" --check "$GOLDEN" --junit "$REPORTS/junit.xml" \
    --check-report "$REPORTS/golden-report.html" || status=$?
echo "ci: JUnit report $REPORTS/junit.xml, golden report $REPORTS/golden-report.html"
exit $status
