#!/usr/bin/env bash
# Drives 'magalign render' from outside: a tiny run writes its frames, render draws them
# (by default the last, by index, by time, each view, slab, arrows, sizes) and a packing
# file; bad parameters exit 2 naming the flag and what it may be.
# Usage: test_render_cli.sh PATH/TO/magalign
set -u
M=$1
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

# png_is FILE W H: a PNG signature and an IHDR of that width and height.
png_is() {
  [ -s "$1" ] || { fail "$1 was not written"; return; }
  [ "$(head -c 8 "$1" | od -An -tx1 | tr -d ' \n')" = "89504e470d0a1a0a" ] || { fail "$1 has no PNG signature"; return; }
  local w h
  w=$(od -An -tu1 -j16 -N4 "$1" | awk '{print $1*16777216 + $2*65536 + $3*256 + $4}')
  h=$(od -An -tu1 -j20 -N4 "$1" | awk '{print $1*16777216 + $2*65536 + $3*256 + $4}')
  [ "$w" = "$2" ] && [ "$h" = "$3" ] || fail "$1 is $w x $h, expected $2 x $3"
}

TINY=(--preset quick --set particles.count=60 --set container.initial_height_d=10
      --set packing.settle_max_us=5 --set alignment.duration_us=0.05 --set output.snapshot_count=4)
R="$WORK/run"
expect 0 "$M" run "${TINY[@]}" --out "$R" --quiet
# t = 0, 4 snapshots and the end (which step rounding may set apart from the last snapshot).
n=$(ls "$R/frames" | grep -c '^frame-[0-9]*\.bin$')
[ "$n" -ge 5 ] && [ "$n" -le 6 ] || fail "expected 5 or 6 frames, found $n"
ls "$R/frames" | grep -q '\.tmp$' && fail "a half-written frame was left"

expect 0 "$M" render "$R" --out "$WORK/last.png";      says "frame $((n - 1)) of $n"; says "1024 x 1024"
png_is "$WORK/last.png" 1024 1024
expect 0 "$M" render "$R" --frame 0 --view front --width 320 --height 200 --out "$WORK/first.png"
says "frame 0 of $n (t = 0 us)"
png_is "$WORK/first.png" 320 200
expect 0 "$M" render "$R" --t 0.026 --view top --slab 2 --arrows --width 256 --out "$WORK/sub/t.png"
says "frame 2 of $n (t = 0.025"  # 0.025 us, to the nearest cycle of the dipoles; says "top view"
png_is "$WORK/sub/t.png" 256 256
expect 0 "$M" render --packing "$R/packing.bin" --height 128 --out "$WORK/packing.png"
says "the bed of"
png_is "$WORK/packing.png" 128 128
expect 0 "$M" --help; says "magalign render DIR"

expect 2 "$M" render "$R" --view side --out "$WORK/x.png";       says "--view must be one of iso, front, top"
expect 2 "$M" render "$R" --width 63 --out "$WORK/x.png";        says "--width must be a whole number of pixels from 64 to 4096"
expect 2 "$M" render "$R" --height 4097 --out "$WORK/x.png";     says "--height must be a whole number of pixels from 64 to 4096"
expect 2 "$M" render "$R" --width 1e3 --out "$WORK/x.png";       says "--width"
expect 2 "$M" render "$R" --slab 0 --out "$WORK/x.png";          says "--slab must be a positive thickness"
expect 2 "$M" render "$R" --frame "$n" --out "$WORK/x.png";      says "--frame must be from 0 to $((n - 1))"
expect 2 "$M" render "$R" --frame -1 --out "$WORK/x.png";        says "--frame must be a whole number"
expect 2 "$M" render "$R" --t -3 --out "$WORK/x.png";            says "--t must be"
expect 2 "$M" render "$R" --frame 1 --t 0 --out "$WORK/x.png";   says "not both"
expect 2 "$M" render "$R";                                       says "needs --out FILE.png"
expect 2 "$M" render --out "$WORK/x.png";                        says "needs one result folder DIR"
expect 2 "$M" render --packing "$R/packing.bin" --frame 0 --out "$WORK/x.png"; says "--frame picks a frame"
expect 2 "$M" render "$R" --bogus --out "$WORK/x.png";           says "unknown option --bogus"
expect 2 "$M" render "$R" --arrows=yes --out "$WORK/x.png";      says "--arrows takes no value"
[ -e "$WORK/x.png" ] && fail "a refused render wrote its --out"
expect 3 "$M" render "$WORK/nowhere" --out "$WORK/x.png";        says "not found"
mkdir -p "$WORK/empty"
expect 3 "$M" render "$WORK/empty" --out "$WORK/x.png";          says "holds no frames"
expect 3 "$M" render --packing "$R/spec.json" --out "$WORK/x.png"; says "cannot use it as a packing"

# Plots of CSV columns: a run's series, and a sweep-like table split by a column.
expect 0 "$M" plot "$R/series.csv" "B=$R/series.csv" --y alpha --x-scale 1e6 --out "$WORK/plot/alpha.png"
says "2 curves"
png_is "$WORK/plot/alpha.png" 1200 800
printf 'particles.shape,alignment.field_T,n_jobs,n_succeeded,alpha_final_mean,alpha_final_std\n' > "$WORK/sweep.csv"
printf 'sphere,0.1,2,2,0.52,0.01\nsphere,1,2,2,0.99,0.002\nrod,0.1,2,2,0.4,\nrod,1,2,2,0.9,0.05\n' >> "$WORK/sweep.csv"
expect 0 "$M" plot "$WORK/sweep.csv" --x alignment.field_T --y alpha_final_mean --err alpha_final_std --group particles.shape \
  --logx --width 640 --height 400 --out "$WORK/plot/field.png"
says "2 curves, 4 points"
png_is "$WORK/plot/field.png" 640 400
expect 0 "$M" plot "$WORK/sweep.csv" --x alignment.field_T --y alpha_final_mean --where particles.shape=rod --out "$WORK/plot/rod.png"
says "1 curve, 2 points"
printf 'alignment.field_direction,alignment.field_T,alpha_final_mean\n"[0,0,1]",0.1,0.5\n"[0,0,1]",1,0.9\n"[1,0,0]",1,0.8\n' > "$WORK/quoted.csv"
expect 0 "$M" plot "$WORK/quoted.csv" --x alignment.field_T --y alpha_final_mean --group alignment.field_direction \
  --where 'alignment.field_direction=[0,0,1]' --out "$WORK/plot/quoted.png"
says "1 curve, 2 points"
printf 'a,b\n"1,2\n' > "$WORK/open.csv"
expect 3 "$M" plot "$WORK/open.csv" --x a --y b --out "$WORK/x.png"; says "line 2 has a quote that is not closed"
expect 2 "$M" plot "$R/series.csv" --y nope --out "$WORK/x.png";  says 'has no column "nope"; its columns are t_s, step, alpha'
expect 2 "$M" plot "$WORK/sweep.csv" --x particles.shape --y alpha_final_mean --out "$WORK/x.png"; says 'holds "sphere", not a number'
expect 2 "$M" plot "$R/series.csv" --y alpha --logx --out "$WORK/x.png"; says "cannot be drawn on a logarithmic axis"
expect 2 "$M" plot "$R/series.csv" --y alpha --width 100 --out "$WORK/x.png"; says "--width must be a whole number of pixels from 320"
expect 2 "$M" plot "$R/series.csv" --y alpha --where shape --out "$WORK/x.png"; says "--where needs COLUMN=VALUE"
expect 2 "$M" plot "$R/series.csv" --out "$WORK/x.png";           says "needs --y COLUMN"
[ -e "$WORK/x.png" ] && fail "a refused plot wrote its --out"
expect 3 "$M" plot "$WORK/nowhere.csv" --y alpha --out "$WORK/x.png"; says "nowhere.csv"

# A fresh run in the same folder drops the frames of the earlier one.
touch "$R/frames/frame-9999999999.bin"
expect 0 "$M" run "${TINY[@]}" --out "$R" --quiet
[ -e "$R/frames/frame-9999999999.bin" ] && fail "a fresh run kept a stale frame"

if [ "$failures" -gt 0 ]; then
  echo "$failures check(s) failed"
  exit 1
fi
echo "all render CLI checks passed"
