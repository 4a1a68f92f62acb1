#!/usr/bin/env bash
# Installs third-party robot descriptions that example studies use into .models/.
# Nothing here is committed; the default robot lives in studies/models/.
set -euo pipefail
exit 0
