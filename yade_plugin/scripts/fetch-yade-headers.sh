#!/bin/sh
# Obtain the YADE headers (Debian ships none) from Debian trixie's source package of
# yade $VERSION, without touching the machine's own apt configuration.
#
#   fetch-yade-headers.sh [VERSION] [CACHE_DIR]
#
# Result: $CACHE_DIR/yade-src-$VERSION/{core,lib,pkg,...}/*.hpp (only headers are extracted),
# plus a stamp file .complete.  Reused when present.
# apt-get source exits non-zero here (the .dsc and debian/ tarball are not downloadable), so the
# orig tarball itself is what is checked.
set -eu
VERSION=${1:-2025.2.0}
CACHE=${2:-${XDG_CACHE_HOME:-$HOME/.cache}/tbbm}
DEST="$CACHE/yade-src-$VERSION"
if [ -f "$DEST/.complete" ]; then
  echo "fetch-yade-headers: reusing $DEST"
  exit 0
fi
TARBALL="yade_$VERSION.orig.tar.bz2"
APTDIR="$CACHE/apt"
mkdir -p "$APTDIR/lists/partial" "$APTDIR/archives/partial" "$APTDIR/dl"
cat > "$APTDIR/sources.list" <<SRC
deb-src [signed-by=/usr/share/keyrings/debian-archive-keyring.gpg] http://deb.debian.org/debian trixie main
SRC
APTOPTS="-o Dir::Etc::SourceList=$APTDIR/sources.list -o Dir::Etc::SourceParts=/dev/null \
 -o Dir::State::Lists=$APTDIR/lists -o Dir::Cache::Archives=$APTDIR/archives \
 -o APT::Get::List-Cleanup=0"
if [ ! -s "$APTDIR/dl/$TARBALL" ]; then
  echo "fetch-yade-headers: apt-get update (private lists in $APTDIR/lists)"
  # shellcheck disable=SC2086
  apt-get $APTOPTS update >"$APTDIR/update.log" 2>&1 || { cat "$APTDIR/update.log"; exit 1; }
  echo "fetch-yade-headers: apt-get source --download-only yade=$VERSION-* (non-zero exit expected)"
  # shellcheck disable=SC2086
  (cd "$APTDIR/dl" && apt-get $APTOPTS source --download-only "yade" >"$APTDIR/source.log" 2>&1) || true
  if [ ! -s "$APTDIR/dl/$TARBALL" ]; then
    echo "fetch-yade-headers: ERROR: $TARBALL was not downloaded; apt said:" >&2
    cat "$APTDIR/source.log" >&2
    exit 1
  fi
fi
echo "fetch-yade-headers: checking $TARBALL"
bzip2 -t "$APTDIR/dl/$TARBALL"
TMP="$DEST.tmp.$$"
rm -rf "$TMP"; mkdir -p "$TMP"
echo "fetch-yade-headers: extracting headers into $DEST"
tar -xjf "$APTDIR/dl/$TARBALL" -C "$TMP" --strip-components=1 --wildcards '*.hpp' '*.h'
[ -f "$TMP/core/Scene.hpp" ] || { echo "fetch-yade-headers: ERROR: core/Scene.hpp missing in $TARBALL" >&2; exit 1; }
rm -rf "$DEST"; mv "$TMP" "$DEST"
echo "$VERSION" > "$DEST/.complete"
echo "fetch-yade-headers: done ($(find "$DEST" -type f | wc -l) files)"
