#!/usr/bin/env bash
# Open3D needs the system library libusb-1.0 (without it `import open3d` fails with
# "libusb-1.0.so.0: cannot open shared object file"). Install it when we can, or say
# exactly what to run.
set -u
if ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then
  exit 0
fi
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
  echo "installing libusb-1.0-0 (needed by Open3D)..."
  (apt-get install -y -qq libusb-1.0-0 >/dev/null 2>&1 || (apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq libusb-1.0-0 >/dev/null 2>&1)) && exit 0
fi
echo "rockcat needs the system library libusb-1.0 for Open3D: run 'sudo apt-get install libusb-1.0-0' (Debian/Ubuntu) and retry." >&2
exit 1
