#!/usr/bin/env bash
# Drives the magalign binary from outside: exit codes, messages, the files of a run, reuse of
# a packing, and an interrupted run resumed to the same result as an uninterrupted one.
# Usage: test_cli.sh PATH/TO/magalign
set -u
M=$1
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
failures=0

fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

# expect CODE CMD... : runs CMD, keeps stdout+stderr in $WORK/out, checks the exit code.
expect() {
  local want=$1; shift
  "$@" >"$WORK/out" 2>&1
  local got=$?
  [ "$got" -eq "$want" ] || { fail "exit $got, expected $want: $*"; sed 's/^/    /' "$WORK/out"; }
}
# says TEXT : the last command's output contains TEXT.
says() { grep -qF -- "$1" "$WORK/out" || { fail "output lacks \"$1\""; sed 's/^/    /' "$WORK/out"; }; }

# A run that takes well under a second.
TINY=(--preset quick --set particles.count=60 --set container.initial_height_d=10
      --set packing.settle_max_us=5 --set alignment.duration_us=0.05)

expect 0 "$M" --help;            says "Exit codes"; says "130"
expect 0 "$M" help;              says "magalign resume DIR"
expect 0 "$M" --version;         says "magalign "
expect 2 "$M";                   says "Usage:"
expect 2 "$M" frobnicate;        says "unknown command"
expect 2 "$M" run --out "$WORK/x";                         says "give SPEC.json or --preset"
expect 2 "$M" run --preset quick;                          says "needs --out DIR"
expect 2 "$M" run --preset nope --out "$WORK/x";           says "valid presets: quick"
expect 2 "$M" run --preset quick --bogus --out "$WORK/x";  says "unknown option --bogus"
expect 2 "$M" validate --preset quick --set field_T;       says "--set expects key.path=value"
expect 3 "$M" validate "$WORK/missing.json";               says "cannot open for reading"

expect 0 "$M" presets;           says "paper-1.4T"
expect 0 "$M" presets paper-0.5T
cp "$WORK/out" "$WORK/p05.json"
expect 0 "$M" validate "$WORK/p05.json";  says "ok"; says "final lid height    11.55 d"
expect 2 "$M" presets nope;      says "unknown preset"

printf '{"alignment": {"feild_T": 1}, "material": {"friction": 1.5}}' >"$WORK/bad.json"
expect 2 "$M" validate "$WORK/bad.json"
says "/alignment/feild_T: unknown key"; says "did you mean \"field_T\""
says "/material/friction: must be in [0, 1], got 1.5"; says "2 problems"
printf '{"alignment": ' >"$WORK/broken.json"
expect 2 "$M" validate "$WORK/broken.json"; says "is not valid JSON"
expect 2 "$M" validate "$WORK/bad.json" --preset quick; says "not both"

# A whole run and its files.
R="$WORK/run"
expect 0 "$M" run "${TINY[@]}" --out "$R" --quiet
for f in spec.json summary.json series.csv packing_series.csv packing.bin; do
  [ -s "$R/$f" ] || fail "run did not write $f"
done
[ -e "$R/checkpoint.bin" ] && fail "a finished run left checkpoint.bin"
grep -q '"status": "completed"' "$R/summary.json" || fail "summary.json status is not completed"
head -1 "$R/series.csv" | grep -q '^t_s,step,alpha,p2,' || fail "series.csv header"
[ "$(wc -l <"$R/series.csv")" -gt 2 ] || fail "series.csv has no samples"
# The resolved spec is a valid spec and carries the --set values.
expect 0 "$M" validate "$R/spec.json"
grep -q '"count": 60' "$R/spec.json" || fail "spec.json lacks the --set count"

# Stage 2 again from the packing, with another field.
P="$WORK/from_packing"
expect 0 "$M" run "${TINY[@]}" --set alignment.field_T=0.1 --packing "$R/packing.bin" --out "$P" --quiet
grep -q '"packing_source"' "$P/summary.json" || fail "no packing_source in summary.json"
cmp -s "$R/packing.bin" "$P/packing.bin" || fail "a run from a packing keeps no copy of the bed it aligned"
# The name summary.json gives the packing (magalignd's Slurm jobs say "job 12").
expect 0 "$M" run "${TINY[@]}" --packing "$R/packing.bin" --packing-source "job 12" --out "$WORK/named" --quiet
grep -q '"packing_source": "job 12"' "$WORK/named/summary.json" || fail "--packing-source is not the summary's packing_source"
expect 2 "$M" run "${TINY[@]}" --packing-source "job 12" --out "$WORK/y" --quiet
says "--packing-source names a --packing FILE"
expect 2 "$M" run --preset quick --packing "$R/packing.bin" --out "$WORK/y" --quiet
says "cannot start from the packing"
expect 3 "$M" run "${TINY[@]}" --packing "$WORK/none.bin" --out "$WORK/y" --quiet

expect 3 "$M" resume "$R";       says "nothing to resume"
expect 3 "$M" resume "$WORK/nowhere"

# Interrupt a longer run in stage 2, resume it, and compare with an uninterrupted one. The
# interrupt comes once stage 2's first frame is written: 4 us of stage 2 take about a
# hundred thousand steps (seconds), so the run is always still going.
LONG=("${TINY[@]}" --set alignment.duration_us=4)
expect 0 "$M" run "${LONG[@]}" --out "$WORK/ref" --quiet
I="$WORK/interrupted"
"$M" run "${LONG[@]}" --out "$I" --quiet >"$WORK/out" 2>&1 &
pid=$!
for _ in $(seq 600); do
  [ -e "$I/frames/frame-0000000000.bin" ] || ! kill -0 "$pid" 2>/dev/null && break
  sleep 0.05
done
kill -INT "$pid"
wait "$pid"
rc=$?
if [ "$rc" -eq 130 ]; then
  says "continue with: magalign resume"
  says "interrupted in stage alignment"
  [ -s "$I/checkpoint.bin" ] || fail "interrupted run wrote no checkpoint.bin"
  grep -q '"status": "cancelled"' "$I/summary.json" || fail "interrupted summary status"
  expect 0 "$M" resume "$I" --quiet
  cmp -s "$WORK/ref/series.csv" "$I/series.csv" || fail "resumed series.csv differs from the uninterrupted run"
  cmp -s "$WORK/ref/packing_series.csv" "$I/packing_series.csv" || fail "resumed packing_series.csv differs"
  [ -e "$I/checkpoint.bin" ] && fail "resumed run left checkpoint.bin"
else
  fail "the interrupted run exited $rc, expected 130 (interrupted)"
  sed 's/^/    /' "$WORK/out"
fi

# A blow-up is a result: exit 1, summary written with the reason.
B="$WORK/blowup"
expect 1 "$M" run "${TINY[@]}" --set alignment.dt_s=1e-6 --out "$B" --quiet
says "the run failed"
grep -q '"status": "failed"' "$B/summary.json" || fail "failed run summary status"
grep -q '"reason": "..*"' "$B/summary.json" || fail "failed run summary has no reason"

# A sweep: every point into its folder, the second field from the first's packing, the
# same result as a plain run of that point, a table; running it again keeps the points.
S="$WORK/sweep"
cat >"$WORK/sweep.json" <<'JSON'
{"name": "s", "base": {"preset": "quick", "set": {"particles.count": 60, "container.initial_height_d": 10,
  "packing.settle_max_us": 5, "alignment.duration_us": 0.05}},
 "axes": [{"path": "alignment.field_T", "values": [0.2, 1.0]}, {"path": "seed", "values": [1, 2]}]}
JSON
expect 0 "$M" sweep "$WORK/sweep.json" --out "$S" --jobs 2
says "4 points, 2 packings"; says "from the packing of point 0"
says "alignment.field_T,n_jobs,n_succeeded,alpha_final_mean,alpha_final_std"
[ "$(wc -l <"$S/sweep.csv")" -eq 3 ] || fail "sweep.csv should have a header and two rows"
grep -q '^1.0,2,2,0\.' "$S/sweep.csv" || fail "sweep.csv lacks the 1.0 T row with two seeds"
cmp -s "$S/point-000/packing.bin" "$S/point-002/packing.bin" || fail "point 2 did not reuse point 0's packing"
expect 0 "$M" run "${TINY[@]}" --set alignment.field_T=1.0 --set seed=1 --set name="s field_T=1.0 seed=1" \
  --out "$WORK/alone" --quiet
cmp -s "$WORK/alone/series.csv" "$S/point-002/series.csv" || fail "a point from a shared packing differs from a plain run"
expect 0 "$M" sweep "$WORK/sweep.json" --out "$S"
says "kept"
expect 2 "$M" sweep "$WORK/sweep.json";  says "needs --out DIR"
expect 2 "$M" sweep "$WORK/sweep.json" --out "$S" --jobs 0;  says "--jobs needs a whole number"
echo '{"base": {"preset": "quick"}, "axes": [{"path": "alignment.field_T", "values": [-1]}]}' >"$WORK/bad-sweep.json"
expect 2 "$M" sweep "$WORK/bad-sweep.json" --out "$S";  says "/axes/0/values/0"

# The LAMMPS bridge (docs/lammps.md): a run's bed out as a data file and back as a packing
# that starts stage 2 with the same moments.
expect 2 "$M" export lammps --preset quick-rod --out "$WORK/deck";  says "particles.shape: only spheres"
expect 2 "$M" export "$R" --out "$WORK/deck";  says "'magalign export lammps ...'"
expect 0 "$M" export lammps "$R" --out "$WORK/deck";  says "bed.data, the packing of the run"
for f in spec.json start.data in.stage1 in.stage2 bed.data; do
  [ -s "$WORK/deck/$f" ] || fail "export did not write $f"
done
expect 0 "$M" import lammps "$WORK/deck/bed.data" --spec "$R/spec.json" --keep-moments --out "$WORK/bed.bin"
says "--set alignment.easy_axes=packing"
expect 0 "$M" run "$R/spec.json" --set alignment.easy_axes=packing --packing "$WORK/bed.bin" --out "$WORK/from-bed" --quiet
awk -F, 'FNR == 2 { a[++n] = $3 } END { d = a[1] - a[2]; exit !(n == 2 && d * d < 1e-24) }' \
  "$R/series.csv" "$WORK/from-bed/series.csv" || fail "alpha(0) of the imported bed differs from the run's"
sed '12s/^1 1 /1 2 /' "$WORK/deck/bed.data" >"$WORK/bad.data"
expect 2 "$M" import lammps "$WORK/bad.data" --spec "$R/spec.json" --out "$WORK/b.bin"
says "line 12: atom type 2; one atom type expected"
expect 2 "$M" import lammps "$WORK/deck/bed.data" --out "$WORK/b.bin";  says "particles.count is 1000"

if [ "$failures" -gt 0 ]; then
  echo "$failures check(s) failed"
  exit 1
fi
echo "all CLI checks passed"
