#!/bin/sh
# Symbol guard: every yade:: symbol the plugin needs from outside must be defined by the
# installed yade-double libraries (lib*.so and py/yade/*.so). A plugin compiled against newer
# headers may reference a function the installed yade does not export; dlopen would then fail
# and abort yade. Fails listing the missing symbols.
#   check-symbols.sh PLUGIN.so [YADE_LIBDIR]
set -eu
PLUGIN=$1
LIBDIR=${2:-/usr/lib/x86_64-linux-gnu/yade-double}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
nm -D --undefined-only "$PLUGIN" | awk '{print $NF}' | sort -u >"$TMP/undef.mangled"
# keep the symbols that demangle into namespace yade
c++filt <"$TMP/undef.mangled" | paste "$TMP/undef.mangled" - | awk -F'\t' '$2 ~ /yade::/ {print $1}' | sort -u >"$TMP/need"
for lib in "$LIBDIR"/lib*.so "$LIBDIR"/py/yade/*.so; do
  [ -e "$lib" ] && nm -D --defined-only "$lib" 2>/dev/null | awk '{print $NF}'
done | sort -u >"$TMP/have"
# the plugin's own definitions satisfy themselves (weak ones included)
nm -D --defined-only "$PLUGIN" | awk '{print $NF}' | sort -u >>"$TMP/have"
sort -u -o "$TMP/have" "$TMP/have"
comm -23 "$TMP/need" "$TMP/have" >"$TMP/missing"
N=$(wc -l <"$TMP/need")
if [ -s "$TMP/missing" ]; then
  echo "check-symbols: ERROR: $PLUGIN needs yade:: symbols that $LIBDIR does not define:" >&2
  c++filt <"$TMP/missing" | sed 's/^/  /' >&2
  echo "check-symbols: define them in the plugin (weakly, as Cell::bodyFluctuationVelPy) or avoid the header code that references them." >&2
  exit 1
fi
echo "check-symbols: OK ($N yade:: symbols needed, all defined by $LIBDIR)"
