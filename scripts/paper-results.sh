#!/usr/bin/env bash
# The paper's Fig. 2 cases: one packing (stage 1 of paper-1.4T), then stage 2 at 0.1, 0.5
# and 1.4 T from that same bed (a straight run of each preset packs the identical bed: the
# three presets differ only in the field). Prints the Markdown table of docs/RESULTS.md.
# The bed is packed by the paper's literal protocol (packing.protocol "paper"), as part 1 was.
#   bash scripts/paper-results.sh [OUT_DIR]      (default runs/paper)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=build/server/magalign
out=${1:-runs/paper}
mkdir -p "$out"
[ -f "$out/1.4T/summary.json" ] || "$bin" run --preset paper-1.4T --set packing.protocol=paper --out "$out/1.4T" --quiet
for f in 0.1 0.5; do
  [ -f "$out/${f}T/summary.json" ] ||
    "$bin" run --preset "paper-${f}T" --packing "$out/1.4T/packing.bin" --out "$out/${f}T" --quiet
done

key() { sed -n "s/^ *\"$2\": \([^,]*\),\?$/\1/p" "$1/summary.json" | head -1; }
# alpha at the sample nearest to each time (us)
alpha_at() {
  awk -F, -v T="$2" 'NR > 1 { d = $1 * 1e6 - T; if (d < 0) d = -d; if (best == "" || d < best) { best = d; a = $3 } }
                     END { printf "%.4f", a }' "$1/series.csv"
}
times="0 0.05 0.1 0.2 0.5 1 2 3"
printf "| field | %s | alpha_final | t_90 (us) | stage 2 wall (s) |\n" "$(for t in $times; do printf "α(%s µs) | " "$t"; done | sed 's/ | $//')"
printf "|---|%s---|---|---|\n" "$(for t in $times; do printf -- "---|"; done)"
for f in 0.1 0.5 1.4; do
  d="$out/${f}T"
  row="| ${f} T |"
  for t in $times; do row="$row $(alpha_at "$d" "$t") |"; done
  t90=$(key "$d" t90_s)
  [ "$t90" = null ] && t90=- || t90=$(awk -v x="$t90" 'BEGIN { printf "%.3f", x * 1e6 }')
  wall=$(sed -n '/"time_alignment"/,/}/s/^ *"total_s": \([^,]*\),\?$/\1/p' "$d/summary.json")
  printf "%s %.4f | %s | %.0f |\n" "$row" "$(key "$d" alpha_final)" "$t90" "$wall"
done
echo
p="$out/1.4T"
printf "Packing (stage 1, shared): %s steps, %.2f ms simulated, %.0f s wall; lid %.2f d, bed %.2f d, packing fraction %.3f under the bed top (%.3f under the lid), coordination %.2f, settled: %s\n" \
  "$(key "$p" steps_packing)" "$(awk -v x="$(key "$p" packing_time_s)" 'BEGIN{print x*1e3}')" \
  "$(sed -n '/"time_packing"/,/}/s/^ *"total_s": \([^,]*\),\?$/\1/p' "$p/summary.json")" \
  "$(key "$p" lid_height_d)" "$(key "$p" bed_height_d)" "$(key "$p" packing_fraction_bed)" \
  "$(key "$p" packing_fraction_lid)" "$(key "$p" coordination_packed)" "$(key "$p" settled)"
