#!/usr/bin/env bash
# The report's tests open the generated site in a real headless Chromium (Debian's
# package; Playwright drives it and never downloads a browser). Install it when it is
# missing and we can; otherwise say what to run (those tests then skip, saying why).
set -u
for b in chromium chromium-browser google-chrome; do
  command -v "$b" >/dev/null 2>&1 && exit 0
done
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
  echo "installing chromium (the report's browser tests)..."
  (apt-get install -y -qq chromium >/dev/null 2>&1 || (apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq chromium >/dev/null 2>&1)) && exit 0
fi
echo "the report's browser tests need Chromium: run 'sudo apt-get install chromium' (Debian/Ubuntu); they skip without it." >&2
exit 0
