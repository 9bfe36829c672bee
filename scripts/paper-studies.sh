#!/usr/bin/env bash
# The paper's studies (docs/RESULTS.md): sweeps over the field for spheres, dimers and rods,
# over friction at 0.2 T, and friction changed in stage 2 only on the spheres' packings;
# then the figures (docs/figures/*.png) and the tables. A rerun keeps finished points.
#   bash scripts/paper-studies.sh [OUT_DIR] [JOBS]     (default runs/studies, 2 at a time)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=build/server/magalign
out=${1:-runs/studies}
jobs=${2:-2}
figs=docs/figures
mkdir -p "$out" "$figs"

sweep() { "$bin" sweep "scripts/studies/$1.json" --out "$out/$1" --jobs "$jobs" --quiet; }
sweep fields-spheres

# Friction in stage 2 only: the beds of fields-spheres (seeds 1, 2, 3: points 0, 1, 2,
# packed at mu = 0.3), aligned at 0.2 T (friction-stage2) and at 0.1 T
# (friction-stage2-0.1T) with another mu.
key() { sed -n "s/^ *\"$2\": \([^,]*\),\?$/\1/p" "$1/summary.json" | head -1; }
# A sweep.csv row from the alpha_final values on stdin: VALUE,n,n,mean,sample std.
row() {
  awk -v x="$1" '{ s += $1; q += $1 * $1; n++ }
    END { m = s / n; v = n > 1 ? (q - n * m * m) / (n - 1) : 0; if (v < 0) v = 0
          printf "%s,%d,%d,%.17g,%.17g\n", x, n, n, m, sqrt(v) }'
}
stage2_study() {  # DIR FIELD_T MU...
  local dir=$1 field=$2 mu seed
  shift 2
  mkdir -p "$dir"
  for mu in "$@"; do
    for seed in 1 2 3; do
      local run="$dir/mu$mu-seed$seed"
      [ -f "$run/summary.json" ] && grep -q '"status": "completed"' "$run/summary.json" && continue
      "$bin" run --preset paper-1.4T --set alignment.field_T="$field" --set material.friction="$mu" --set seed="$seed" \
        --packing "$out/fields-spheres/point-00$((seed - 1))/packing.bin" --out "$run" --quiet &
      while [ "$(jobs -r | wc -l)" -ge "$jobs" ]; do wait -n; done
    done
  done
  wait
  {
    echo "material.friction,n_jobs,n_succeeded,alpha_final_mean,alpha_final_std"
    for mu in "$@"; do
      for seed in 1 2 3; do key "$dir/mu$mu-seed$seed" alpha_final; done | row "$mu"
    done
  } > "$dir/sweep.csv"
}
s2="$out/friction-stage2"
stage2_study "$s2" 0.2 0.0 0.1 0.2 0.3 0.4 0.5 0.6 0.7 0.8 0.9
stage2_study "$out/friction-stage2-0.1T" 0.1 0.0 0.1 0.2 0.3 0.5 0.9
for s in fields-dimers fields-rods friction; do sweep "$s"; done
# The full friction sweep with mu = 0.3 from the field sweep (0.2 T, seeds 1 and 2: points 3, 4).
mkdir -p "$out/friction-packed"
{
  head -1 "$out/friction/sweep.csv"
  {
    tail -n +2 "$out/friction/sweep.csv"
    for p in 003 004; do key "$out/fields-spheres/point-$p" alpha_final; done | row 0.3
  } | sort -t, -k1,1g
} > "$out/friction-packed/sweep.csv"

# alpha(t) of the spheres at 0.1 ... 1.4 T (seed 1: every third point from 0).
curves=()
i=0
for f in 0.1 0.2 0.3 0.5 0.7 1.0 1.4; do
  curves+=("$f T=$out/fields-spheres/point-$(printf %03d $((3 * i)))/series.csv")
  i=$((i + 1))
done
"$bin" plot "${curves[@]}" --y alpha --x-scale 1e6 --ymin 0.1 --ymax 1.02 --out "$figs/alpha-t-spheres.png" \
  --title "1000 spheres, 3.4 g/cm3, mu = 0.3 (seed 1)" --xlabel "t (us) after the field is switched on" --ylabel "alpha"
"$bin" plot "spheres=$out/fields-spheres/sweep.csv" "dimers=$out/fields-dimers/sweep.csv" \
  "rods of 3=$out/fields-rods/sweep.csv" --x alignment.field_T --y alpha_final_mean --err alpha_final_std --logx \
  --out "$figs/alpha-field.png" --title "alpha after 3 us against the field (mean and std over seeds)" \
  --xlabel "B (T)" --ylabel "alpha_final"
"$bin" plot "packed and aligned at mu=$out/friction-packed/sweep.csv" "aligned at mu, packed at 0.3=$s2/sweep.csv" \
  --x material.friction --y alpha_final_mean --err alpha_final_std --out "$figs/alpha-friction.png" \
  --title "spheres at 0.2 T: alpha after 3 us against friction" --xlabel "mu" --ylabel "alpha_final"
"$bin" plot "aligned at mu, packed at 0.3=$out/friction-stage2-0.1T/sweep.csv" --x material.friction --y alpha_final_mean \
  --err alpha_final_std --out "$figs/alpha-friction-0.1T.png" --title "spheres at 0.1 T: alpha after 3 us against friction" \
  --xlabel "mu" --ylabel "alpha_final"

# The tables of docs/RESULTS.md, from the sweep.csv files.
for t in fields-spheres fields-dimers fields-rods friction-packed friction-stage2 friction-stage2-0.1T; do
  echo
  echo "$t:"
  awk -F, 'NR == 1 { printf "|"; for (i = 1; i <= NF; i++) printf " %s |", $i; printf "\n|"
                     for (i = 1; i <= NF; i++) printf "---|"; printf "\n"; next }
           { printf "|"; for (i = 1; i <= NF; i++) printf " %s |", $i == "" || i < NF - 1 ? $i : sprintf(i == NF ? "%.2g" : "%.5g", $i)
             printf "\n" }' "$out/$t/sweep.csv"
done

# The lubricant question: the mu at which alpha is 6 % above alpha(mu = 0.3), by linear
# interpolation between the grid points of the stage-2 friction studies (none when no
# point reaches it).
for t in friction-stage2 friction-stage2-0.1T; do
  printf "\n%s: " "$t"
  awk -F, 'BEGIN { n = 0 } NR > 1 { mu[n] = $1; a[n] = $4; if ($1 + 0 == 0.3) base = $4; n++ }
    END { target = 1.06 * base; found = ""
          for (i = n - 1; i > 0; i--)
            if ((a[i] - target) * (a[i - 1] - target) <= 0 && a[i] != a[i - 1]) {
              found = mu[i] + (target - a[i]) * (mu[i - 1] - mu[i]) / (a[i - 1] - a[i]); break }
          printf "alpha(0.3) = %.4f; 6 %% more is %.4f: ", base, target
          if (found == "") print "no friction from " mu[0] " to " mu[n - 1] " gives it"
          else printf "mu = %.3f, %.0f %% below 0.3 (the paper: 14 %%, mu = 0.258)\n", found, 100 * (0.3 - found) / 0.3 }' \
    "$out/$t/sweep.csv"
done
