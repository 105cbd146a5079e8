#!/usr/bin/env bash
# Screenshot a report page in headless Chromium (Debian's `chromium` package):
#   tools/screenshot.sh PAGE.html OUT.png [WIDTH HEIGHT]
# The page's own script runs first; its verdict (#page-status) is printed.
set -euo pipefail
page=$(realpath "$1"); out=$2; w=${3:-1280}; h=${4:-2400}
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
flags=(--headless --no-sandbox --disable-gpu --hide-scrollbars --no-first-run "--user-data-dir=$profile")
chromium "${flags[@]}" --virtual-time-budget=10000 --dump-dom "file://$page" 2>/dev/null \
  | grep -o '<p id="page-status"[^>]*>[^<]*' | sed 's/<[^>]*>//'
chromium "${flags[@]}" "--window-size=$w,$h" "--screenshot=$(realpath -m "$out")" "file://$page" 2>/dev/null
