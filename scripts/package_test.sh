#!/usr/bin/env bash
# The Debian package, as a user gets it (issue 11): `cpack -G DEB` in a built release tree
# (argument; default build), installed on the machine with dpkg -i when run as root (removed
# again at the end unless it was installed before), else unpacked with dpkg -x into a
# temporary prefix; then, from a folder outside the source tree, the installed binary
# prints its revision and runs `render` on a scene it ships and `measure` on the pair.
set -euo pipefail
cd "$(dirname "$0")/.."
src=$PWD
build=$(cd "${1:-build}" && pwd)
(cd "$build" && cpack -G DEB >cpack.log 2>&1) || { cat "$build/cpack.log"; exit 1; }
deb=$(ls -t "$build"/stepover_*.deb | head -n 1)
echo "package: built $(basename "$deb") ($(du -k "$deb" | cut -f1) kB)"
work=$(mktemp -d)
removed=0
cleanup() {
  [ "$removed" = 1 ] && dpkg -r stepover >/dev/null
  rm -rf "$work"
}
trap cleanup EXIT
if [ "$(id -u)" = 0 ]; then
  was_installed=$(dpkg-query -W -f='${Status}' stepover 2>/dev/null | grep -c "install ok installed" || true)
  dpkg -i "$deb" >/dev/null
  [ "$was_installed" = 0 ] && removed=1
  prefix=/usr
  echo "package: installed with dpkg -i"
else
  dpkg -x "$deb" "$work/root"
  prefix=$work/root/usr
  echo "package: unpacked with dpkg -x into $prefix (not root)"
fi
bin=$prefix/bin/stepover
data=$prefix/share/stepover
# The modules the binary loads on first use (core/module.h) sit in <prefix>/lib/stepover.
modules=("$prefix/lib/stepover/stepover-pcl.so" "$prefix/lib/stepover/stepover-opencv.so")
for f in "$bin" "${modules[@]}" "$data/scenes/paper_box.json" "$data/scenes/sweeps/default.json" "$data/eval/bounds/ci.json"; do
  [ -e "$f" ] || { echo "package: $f missing" >&2; exit 1; }
done
for f in "$bin" "${modules[@]}"; do
  if grep -qF "$src" "$f"; then echo "package: $f holds the source path $src" >&2; exit 1; fi
done
cd "$work"
unset STEPOVER_DATA_DIR
"$bin" --version
STEPOVER_PROGRESS=0 "$bin" render "$data/scenes/paper_box.json" --out pair
STEPOVER_PROGRESS=0 "$bin" measure pair --out measurement.json
# The robust method loads stepover-pcl.so.
STEPOVER_PROGRESS=0 "$bin" measure pair --method robust --out measurement_robust.json
python3 -c "import json; m = json.load(open('measurement_robust.json')); assert m['obstacles'], m.get('reason')"
echo "package: the installed modules load (robust measure ok)"
python3 - <<'PY'
import json
m = json.load(open("measurement.json"))
t = json.load(open("pair/truth.json"))
box = t["boxes"][0]
assert m["obstacles"], "no obstacle measured: %s" % m.get("reason")
h = m["obstacles"][0]["height"]
print("package: installed stepover measured height %.3f m (truth %.3f m)" % (h, box["height"]))
assert abs(h - box["height"]) < 0.05, "height off by more than 5 cm"
PY
echo "package: ok"
