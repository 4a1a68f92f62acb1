#!/usr/bin/env bash
# Wall-clock speed-up of one study from 1 to N worker threads (default: atr_poses, 1 and 2).
# Every run is --fresh (no cache) into its own temporary folder; the outputs are compared, since
# results must not depend on the thread count.
#   tools/speedup.sh [study.toml] [threads...]
set -euo pipefail
cd "$(dirname "$0")/.."
study=${1:-studies/atr_poses.toml}
shift || true
threads=("$@")
[ ${#threads[@]} -eq 0 ] && threads=(1 2)
cargo build --release --bin stance --quiet
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
name=$(basename "$study" .toml)
base=""
for j in "${threads[@]}"; do
    start=$(date +%s.%N)
    ./target/release/stance study "$study" --fresh --jobs "$j" --out "$tmp/j$j" >/dev/null 2>&1
    end=$(date +%s.%N)
    secs=$(awk -v a="$start" -v b="$end" 'BEGIN { print b - a }')
    [ -z "$base" ] && base=$secs
    awk -v n="$name" -v j="$j" -v s="$secs" -v b="$base" \
        'BEGIN { printf "%s: %2d thread(s) %8.1f s  speed-up %.2f\n", n, j, s, b / s }'
    if [ "$j" != "${threads[0]}" ]; then
        for f in "$tmp/j${threads[0]}/$name"/*.csv; do
            cmp -s "$f" "$tmp/j$j/$name/$(basename "$f")" || echo "  differs from ${threads[0]} thread(s): $(basename "$f")"
        done
    fi
done
