#!/usr/bin/env bash
# Installs Debian's Chromium for the browser tests (tests/common/browser.rs): the trace player
# and the report pages are opened headless, their console read and screenshots compared.
# Idempotent, and never fails: where apt-get is missing, not root, or offline, it says why and
# exits 0, and the browser tests print a loud SKIPPED line instead of running.
set -uo pipefail

skip() {
    echo "install-chromium: $1; browser tests will be SKIPPED" >&2
    exit 0
}

for bin in chromium chromium-browser google-chrome; do
    command -v "$bin" >/dev/null 2>&1 && exit 0
done
command -v apt-get >/dev/null 2>&1 || skip "apt-get not found (not a Debian machine?)"
[ "$(id -u)" = 0 ] || command -v sudo >/dev/null 2>&1 || skip "not root and no sudo"
SUDO=""
[ "$(id -u)" = 0 ] || SUDO="sudo -n"
echo "install-chromium: installing Debian's chromium (once, a few minutes)" >&2
log="$(mktemp)" || skip "no temporary file"
trap 'rm -f "$log"' EXIT
export DEBIAN_FRONTEND=noninteractive
timeout 900 $SUDO apt-get update >"$log" 2>&1 || skip "apt-get update failed (offline?): $(tail -n 1 "$log")"
timeout 1200 $SUDO apt-get install -y --no-install-recommends chromium >>"$log" 2>&1 \
    || skip "apt-get install chromium failed: $(tail -n 1 "$log")"
command -v chromium >/dev/null 2>&1 || skip "chromium is still not on PATH after the install"
echo "install-chromium: $(chromium --version 2>/dev/null || echo chromium installed)" >&2
exit 0
