#!/bin/bash
# Runs `cadence dance` on every song of the given directories against one database for each value of
# one option, and prints one TSV row per dance: db, song, half (parity of the FNV-1a hash of the song's
# name, as bench/score_structure), option value, the ST-PCA match (share of music beats with a
# re-detected motion beat within +-70 ms), chance, variety figures, junctions and those on bar / section
# starts, repeats danced again, the music's duration (s), the clips and source seconds in the speed band
# and the variety weight they gave (plan.h band_material), the intensity step rank correlation, and per
# section "strength:energy" quantiles joined by ";", and the section pairs whose louder section played the
# more energetic material, "ordered/pairs" (plan.h intensity_following). Used for the tables of docs/dance-synthesis.md.
#   scripts/sweep_dance.sh CADENCE DB_DIR OUT_DIR "--option" "v1 v2 ..." "extra args" SONG_DIR...
set -euo pipefail
exe=$1 db=$2 out=$3 option=$4 values=$5 extra=$6
shift 6
mkdir -p "$out"
for dir in "$@"; do
  for song in "$dir"/*.wav "$dir"/*.flac; do
    [ -e "$song" ] || continue
    name=$(basename "${song%.*}")
    for v in $values; do
      plan="$out/$name.$v.plan.json"
      # shellcheck disable=SC2086
      "$exe" dance "$song" --db "$db" -o "$out/$name.$v.bvh" --plan "$plan" $option $v $extra >/dev/null 2>&1 || { echo "failed: $name $v" >&2; continue; }
      python3 - "$plan" "$name" "$v" "$(basename "$db")" <<'PY'
import json, sys
p = json.load(open(sys.argv[1])); name = sys.argv[2]
h = 0xcbf29ce484222325
for c in name.encode(): h = ((h ^ c) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
a = p["alignment"]["stpca"]; v = p["variety"]
rep = sum(1 for s in p["music"].get("sections", []) if s.get("copied_beats"))
print("\t".join(str(x) for x in [sys.argv[4], name, h & 1, sys.argv[3], round(a["share_within_tolerance"], 4), round(a["chance_share"], 4),
      v.get("distinct_clips"), round(v.get("top_clip_share", 0), 4), round(v.get("repeated_source_share", 0), 4),
      len(p["transitions"]), p.get("junctions_on_bar_starts"), p.get("junctions_on_section_starts"), rep,
      round(p["music"]["duration_s"], 2), v.get("clips_in_band"), round(v.get("source_s_in_band", 0), 2), round(v.get("variety_weight", 0), 3),
      p["intensity"]["step_rank_correlation"],
      ";".join("%.3f:%s" % (s["strength_quantile"], "nan" if s["energy_quantile"] is None else "%.3f" % s["energy_quantile"])
               for s in p["intensity"]["sections"]),
      "%s/%s" % (p["intensity"].get("section_pairs_ordered"), p["intensity"].get("section_pairs"))]))
PY
    done
  done
done
