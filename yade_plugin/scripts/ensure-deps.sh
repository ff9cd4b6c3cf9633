#!/bin/sh
# Install the build dependencies of the YADE plugin with apt-get, only those that are missing.
# Runs `apt-get update` once, and only when something has to be installed.
#   ensure-deps.sh [package ...]   (default: the list below)
set -eu
PKGS=${*:-"libboost-all-dev libeigen3-dev python3-dev libopenmpi-dev yade"}
MISSING=""
for p in $PKGS; do
  if dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then :; else
    MISSING="$MISSING $p"
  fi
done
if [ -z "$MISSING" ]; then
  echo "ensure-deps: all present ($PKGS)"
  exit 0
fi
if [ "$(id -u)" != 0 ]; then SUDO=sudo; else SUDO=; fi
echo "ensure-deps: missing:$MISSING"
echo "ensure-deps: running: $SUDO apt-get update"
$SUDO apt-get update
echo "ensure-deps: running: $SUDO apt-get install -y --no-install-recommends$MISSING"
# shellcheck disable=SC2086
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends $MISSING
