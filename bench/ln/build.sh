#!/bin/sh
# Build bench/ln's ln-render against a local checkout of fogleman/ln, offline.
#   sh bench/ln/build.sh /path/to/ln-checkout [OUT]   (or LN_SRC=/path sh bench/ln/build.sh)
# ln predates Go modules (no go.mod), so it builds in GOPATH mode: the checkout is linked
# into a temporary GOPATH beside Debian's Go sources, where its one dependency, fogleman/gg
# (for WriteToPNG, not used here), comes from golang-github-fogleman-gg-dev.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
src=${1:-${LN_SRC:-}}
out=${2:-$here/ln-render}
[ -n "$src" ] && [ -f "$src/ln/scene.go" ] || { echo "usage: build.sh LN_CHECKOUT [OUT] (LN_CHECKOUT/ln/scene.go must exist)" >&2; exit 2; }
src=$(cd "$src" && pwd)
command -v go >/dev/null || { echo "build.sh: go not found (apt-get install golang-go)" >&2; exit 2; }
[ -d /usr/share/gocode/src/github.com/fogleman/gg ] || { echo "build.sh: fogleman/gg not found (apt-get install golang-github-fogleman-gg-dev)" >&2; exit 2; }
gopath=$(mktemp -d)
trap 'rm -rf "$gopath"' EXIT
mkdir -p "$gopath/src/github.com/fogleman" "$gopath/src/lnrender"
ln -s "$src" "$gopath/src/github.com/fogleman/ln"
cp "$here/main.go" "$gopath/src/lnrender/"
cd "$gopath/src/lnrender"
GO111MODULE=off GOPATH="$gopath:/usr/share/gocode" GOFLAGS= GOCACHE="${GOCACHE:-$gopath/cache}" \
    go build -o "$out" .
echo "$out"
