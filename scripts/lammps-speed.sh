#!/usr/bin/env bash
# Stage 2 of one bed in LAMMPS (1 and 2 MPI ranks) and in magalign: the 1000-sphere paper
# bed, the 2.5 d dipole cutoff, the same fixed dt and number of steps; prints
# particle-steps per second of each and the ratio. Run it on a quiet machine for figures.
#   bash scripts/lammps-speed.sh [OUT_DIR] [STEPS]     (after scripts/build.sh; default runs/lammps-speed, 4000)
set -euo pipefail
cd "$(dirname "$0")/.."
command -v lmp >/dev/null || { echo "needs LAMMPS: bash scripts/install-deps.sh" >&2; exit 2; }
bin=${MAGALIGN:-build/server/magalign}
out=${1:-runs/lammps-speed}
steps=${2:-4000}
dt=3.5e-11
mkdir -p "$out"
[ -f "$out/pack/packing.bin" ] ||
  "$bin" run --preset paper-1.4T --set packing.protocol=paper --set alignment.duration_us=0.001 --out "$out/pack" --quiet
duration_us=$(awk -v n="$steps" -v dt="$dt" 'BEGIN { printf "%.17g", n * dt * 1e6 }')
sets=(--set alignment.dt_s="$dt" --set alignment.duration_us="$duration_us" --set alignment.dipole_cutoff_d=2.5
      --set output.sample_every_us="$(awk -v dt="$dt" 'BEGIN { printf "%.17g", 500 * dt * 1e6 }')"
      --set output.snapshot_count=1)
"$bin" export lammps "$out/pack" "${sets[@]}" --out "$out/deck" >/dev/null

# magalign on 1 thread with the dipoles every step (LAMMPS's scheme), then with its default
# of every 10 steps on 1 and 2 threads.
printf "| code | threads or ranks | dipoles every | steps | particle-steps/s |\n|---|---|---|---|---|\n"
for run in "1 1" "1 10" "2 10"; do
  read -r threads every <<<"$run"
  dir="$out/magalign-t$threads-k$every"
  "$bin" run "$out/pack/spec.json" "${sets[@]}" --set numerics.threads="$threads" --set numerics.dipole_every="$every" \
    --packing "$out/pack/packing.bin" --out "$dir" --quiet
  rate=$(sed -n 's/.*"time_alignment": *{[^}]*"particle_steps_per_s": *\([0-9.e+-]*\).*/\1/p' <(tr -d '\n' < "$dir/summary.json"))
  printf "| magalign | %s | %s | %s | %.4g |\n" "$threads" "$every" "$steps" "$rate"
done
for np in 1 2; do
  (cd "$out/deck" && mpirun --allow-run-as-root --oversubscribe -np "$np" lmp -in in.stage2 -log "log.$np" -screen none)
  # "Loop time of T on N procs for S steps with A atoms", of the run (the deck ends with a "run 0" for its last output)
  theirs=$(awk '/^Loop time of/ && $9 > 0 { t = $4; s = $9; a = $12 } END { printf "%.6g", a * s / t }' "$out/deck/log.$np")
  printf "| LAMMPS | %s MPI | 1 | %s | %.4g |\n" "$np" "$steps" "$theirs"
done
