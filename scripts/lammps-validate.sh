#!/usr/bin/env bash
# The statistical check against LAMMPS (docs/VALIDATION.md): the paper bed packed once by
# magalign, then stage 2 at 0.1, 0.5, 1.0 and 1.4 T from that bed with the same moments in
# both codes, at the same dt (magalign's auto dt for the field), with LAMMPS's contact lever
# (material.contact_lever "radius") and no contact springs in either (a data file holds
# none). Prints the Markdown table of alpha at 20, 50, 100, 200, 400 and 1000 ns.
#   bash scripts/lammps-validate.sh [OUT_DIR] [MPI_RANKS]   (after scripts/build.sh; default runs/lammps, 2)
set -euo pipefail
cd "$(dirname "$0")/.."
command -v lmp >/dev/null || { echo "needs LAMMPS: bash scripts/install-deps.sh" >&2; exit 2; }
bin=${MAGALIGN:-build/server/magalign}
out=${1:-runs/lammps}
ranks=${2:-2}
times_ns=(0 20 50 100 200 400 1000)
mkdir -p "$out"
# One packing of the paper bed (stage 1 of paper-1.4T; stage 2 cut short).
[ -f "$out/pack/packing.bin" ] ||
  "$bin" run --preset paper-1.4T --set packing.protocol=paper --set alignment.duration_us=0.001 --out "$out/pack" --quiet

# alpha at each of times_ns from a CSV with t_s in column 1 and alpha in column $2 (the row
# nearest each time).
alpha_at() {
  awk -F, -v col="$2" -v list="${times_ns[*]}" '
    BEGIN { n = split(list, want, " "); for (k = 1; k <= n; k++) best[k] = 1e9 }
    NR > 1 { t = $1 * 1e9; for (k = 1; k <= n; k++) if ((t - want[k])^2 < best[k]) { best[k] = (t - want[k])^2; a[k] = $col } }
    END { for (k = 1; k <= n; k++) printf " %.4f |", a[k]; print "" }' "$1"
}

printf "| field (T) | code |"; for t in "${times_ns[@]}"; do printf " α(%s ns) |" "$t"; done; echo
printf "|---|---|"; for _ in "${times_ns[@]}"; do printf -- "---|"; done; echo
for f in 0.1 0.5 1.0 1.4; do
  deck="$out/deck-${f}T"
  sets=(--set alignment.field_T="$f" --set alignment.duration_us=1.0 --set material.contact_lever=radius
        --set output.sample_every_us=0.002 --set output.snapshot_count=1)
  # The moments magalign draws for the bed, into bed.data; LAMMPS runs stage 2 from it.
  "$bin" export lammps "$out/pack" "${sets[@]}" --out "$deck" >/dev/null
  [ -f "$deck/alpha.csv" ] || (cd "$deck" && mpirun --allow-run-as-root --oversubscribe -np "$ranks" \
                                 lmp -in in.stage2 -log log.lammps -screen none)
  # magalign from the same bed.data, moments kept.
  "$bin" import lammps "$deck/bed.data" --spec "$deck/spec.json" --keep-moments --out "$deck/bed.bin" >/dev/null
  [ -f "$out/magalign-${f}T/summary.json" ] ||
    "$bin" run "$deck/spec.json" --set alignment.easy_axes=packing --packing "$deck/bed.bin" \
      --out "$out/magalign-${f}T" --quiet
  printf "| %s | LAMMPS |" "$f"; alpha_at "$deck/alpha.csv" 3
  printf "| | magalign |"; alpha_at "$out/magalign-${f}T/series.csv" 3
done
