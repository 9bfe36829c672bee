#!/usr/bin/env bash
# 'magalign export frames' and 'magalign render --pole-figure' from outside: a tiny run's
# frames exported as extended XYZ, LAMMPS dump and .vtp with frames.pvd, then read back by
# the programs of the field, not by magalign: VTK (Debian python3-vtk9, frame_readers.py)
# for .vtp and .pvd, LAMMPS read_dump (Debian lmp) for the dumps. Bad use exits 2 naming
# the flag.
# Usage: test_frame_readers.sh PATH/TO/magalign
set -u
M=$1
HERE=$(cd "$(dirname "$0")" && pwd)
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
failures=0

fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
expect() {
  local want=$1; shift
  "$@" >"$WORK/out" 2>&1
  local got=$?
  [ "$got" -eq "$want" ] || { fail "exit $got, expected $want: $*"; sed 's/^/    /' "$WORK/out"; }
}
says() { grep -qF -- "$1" "$WORK/out" || { fail "output lacks \"$1\""; sed 's/^/    /' "$WORK/out"; }; }

TINY=(--preset quick --set particles.count=60 --set container.initial_height_d=10
      --set packing.settle_max_us=5 --set alignment.duration_us=0.05 --set output.snapshot_count=4)
R="$WORK/run"
X="$WORK/export"
expect 0 "$M" run "${TINY[@]}" --out "$R" --quiet
n=$(ls "$R/frames" | grep -c '^frame-[0-9]*\.bin$')
[ "$n" -ge 5 ] || fail "expected 5 or more frames, found $n"

expect 0 "$M" export frames "$R" --format extxyz --out "$X/extxyz";        says "wrote $n extxyz files"
expect 0 "$M" export frames "$R" --format lammps-dump --out "$X/dump";     says "wrote $n lammps-dump files"
expect 0 "$M" export frames "$R" --format vtp --out "$X/vtp";              says "and frames.pvd"
for f in "$R"/frames/frame-*.bin; do
  b=$(basename "$f" .bin)
  for e in extxyz/$b.xyz dump/$b.dump vtp/$b.vtp; do [ -s "$X/$e" ] || fail "$e was not written"; done
done

# VTK reads every .vtp and the collection, with the positions, moments and cos phi of the
# extended XYZ files.
/usr/bin/python3 "$HERE/frame_readers.py" "$X" >"$WORK/out" 2>&1 || { fail "VTK did not read the files back"; sed 's/^/    /' "$WORK/out"; }

# LAMMPS read_dump takes the first and last dump: every sphere, at its place.
for d in $(ls "$X/dump" | sed -n '1p;$p'); do
  step=$(sed -n 2p "$X/dump/$d")
  read -r _ side < <(sed -n 6p "$X/dump/$d")
  read -r _ lid < <(sed -n 8p "$X/dump/$d")
  cat >"$WORK/in.read" <<IN
units si
atom_style atomic
boundary f f f
region box block 0 $side 0 $side 0 $lid
create_box 1 box
mass 1 1.0
read_dump $X/dump/$d $step x y z box yes add keep
write_dump all custom $WORK/back.dump id x y z modify sort id format float %.9g
IN
  (cd "$WORK" && lmp -in in.read -log none -echo none -screen none) || { fail "lmp read_dump failed on $d"; continue; }
  grep -q "^$(sed -n 4p "$X/dump/$d")\$" <(sed -n 4p "$WORK/back.dump") || fail "$d: lmp read another atom count"
  diff <(tail -n +10 "$X/dump/$d" | awk '{print $1, $4, $5, $6}') <(tail -n +10 "$WORK/back.dump") >/dev/null ||
    fail "$d: the positions lmp read are not those written"
done

# Pole figures from the command line: the last frame, the first, a packing.
expect 0 "$M" render "$R" --pole-figure --out "$WORK/pf.png";                 says "1200 x 600, pole figure of 60 easy axes"
expect 0 "$M" render "$R" --frame 0 --pole-figure --height 400 --out "$WORK/pf0.png"; says "800 x 400"; says "frame 0 of $n"
expect 0 "$M" render --packing "$R/packing.bin" --pole-figure --out "$WORK/pfp.png"; says "the bed of"
[ "$(head -c 8 "$WORK/pf.png" | od -An -tx1 | tr -d ' \n')" = "89504e470d0a1a0a" ] || fail "pf.png is not a PNG"

# Bad use: exit 2 naming what to give.
expect 2 "$M" export frames "$R" --out "$X/none";                      says "--format extxyz, lammps-dump or vtp"
expect 2 "$M" export frames "$R" --format viewer --out "$X/none";      says "--format must be one of extxyz, lammps-dump, vtp"
expect 2 "$M" export frames "$R" --format vtp;                         says "needs --out DIR"
expect 3 "$M" export frames "$WORK/nothing" --format vtp --out "$X/n"; says "not found"
expect 2 "$M" export vtp "$R" --out "$X/none";                          says "'magalign export frames RUN_DIR ...'"
expect 2 "$M" render "$R" --pole-figure --view top --out "$WORK/x.png"; says "--view is for the picture of the bed"
expect 2 "$M" render "$R" --pole-figure --height 100 --out "$WORK/x.png"; says "--height must be a whole number of pixels from 320 to 2048"

if [ "$failures" -ne 0 ]; then echo "$failures failure(s)"; exit 1; fi
echo "all frame export and pole figure checks passed"
