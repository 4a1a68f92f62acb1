#!/usr/bin/env bash
# Renders OUT/index.html in headless Chromium to OUT/index.png (1280 px wide), the picture of
# the report a reader sees first. Never fails `make study`: without Chromium
# (tools/install-chromium.sh installs it) it says so and exits 0.
set -uo pipefail
out="${1:-output}"
page="$out/index.html"
[ -f "$page" ] || { echo "screenshot-index: no $page (run the studies first)" >&2; exit 0; }
bin=""
for b in "${STANCE_CHROMIUM:-}" chromium chromium-browser google-chrome; do
    [ -n "$b" ] && command -v "$b" >/dev/null 2>&1 && { bin="$b"; break; }
done
[ -n "$bin" ] || { echo "screenshot-index: chromium not found, $out/index.png SKIPPED (tools/install-chromium.sh installs it)" >&2; exit 0; }
profile="$(mktemp -d)" || exit 0
trap 'rm -rf "$profile"' EXIT
abs="$(cd "$out" && pwd)"
if timeout 120 "$bin" --headless --no-sandbox --disable-gpu --no-first-run --hide-scrollbars \
    --disable-background-networking --user-data-dir="$profile" --window-size=1280,2400 \
    --virtual-time-budget=3000 --screenshot="$abs/index.png" "file://$abs/index.html" \
    >/dev/null 2>&1; then
    echo "screenshot-index: $out/index.png" >&2
else
    echo "screenshot-index: chromium failed, $out/index.png not written" >&2
fi
exit 0
