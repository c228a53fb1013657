#!/usr/bin/env bash
# Make the local Debian bookworm base image the docker image is built FROM where no
# image registry is reachable (docker/Dockerfile's BASE build argument; default the
# public debian:bookworm):
#
#   bash scripts/docker_base.sh [TAG]        # default TAG local/debian:bookworm
#
# Needs root, a running Docker engine and debootstrap (apt-get install debootstrap).
# Reuses the image when TAG exists. The rootfs is a debootstrap minbase of bookworm from
# the machine's own Debian mirror; the machine's extra CA certificates
# (/usr/local/share/ca-certificates) are copied in, so that pip inside the build trusts
# the same TLS interception the host does once ca-certificates is installed there
# (docker/Dockerfile does that first).
set -euo pipefail
TAG=${1:-local/debian:bookworm}
say() { printf '[docker_base] %s\n' "$*"; }
if docker image inspect "$TAG" >/dev/null 2>&1; then
  say "$TAG exists"; exit 0
fi
command -v debootstrap >/dev/null || { say "debootstrap missing: apt-get install debootstrap"; exit 1; }
# the mirror this machine's apt uses (deb822 sources, or a classic sources.list line)
MIRROR=$(sed -n 's/^URIs: *\([^ ]*\).*/\1/p' /etc/apt/sources.list.d/*.sources 2>/dev/null | grep -v security | head -1)
[ -n "$MIRROR" ] || MIRROR=$(awk '$1=="deb" && $3=="bookworm" {print $2; exit}' /etc/apt/sources.list 2>/dev/null)
MIRROR=${MIRROR:-http://deb.debian.org/debian}
ROOTFS=$(mktemp -d /tmp/anyteleop-rootfs.XXXXXX)
trap 'rm -rf "$ROOTFS"' EXIT
say "debootstrap bookworm from $MIRROR (about a minute)"
log=$(mktemp)
if ! debootstrap --variant=minbase bookworm "$ROOTFS" "$MIRROR" >"$log" 2>&1; then
  tail -30 "$log"; rm -f "$log"; say "debootstrap failed"; exit 1
fi
rm -f "$log"
mkdir -p "$ROOTFS/usr/local/share/ca-certificates"
cp /usr/local/share/ca-certificates/*.crt "$ROOTFS/usr/local/share/ca-certificates/" 2>/dev/null || true
rm -rf "$ROOTFS"/var/cache/apt/archives/*.deb "$ROOTFS"/var/lib/apt/lists/*
tar -C "$ROOTFS" -c . | docker import - "$TAG" >/dev/null
say "made $TAG"
