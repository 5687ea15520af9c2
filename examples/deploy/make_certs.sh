#!/usr/bin/env bash
# A private certificate authority and a server certificate for the bridge's Zenoh router.
# Usage: make_certs.sh DIR   (writes ca.pem, ca.key, router.pem, router.key)
set -euo pipefail
d=${1:?usage: make_certs.sh DIR}
mkdir -p "$d"
openssl req -x509 -newkey rsa:2048 -nodes -days 365 -subj "/CN=spanwise-ca" \
  -keyout "$d/ca.key" -out "$d/ca.pem" 2>/dev/null
openssl req -newkey rsa:2048 -nodes -subj "/CN=localhost" \
  -keyout "$d/router.key" -out "$d/router.csr" 2>/dev/null
printf 'subjectAltName=DNS:localhost,IP:127.0.0.1\n' > "$d/san.ext"
openssl x509 -req -in "$d/router.csr" -CA "$d/ca.pem" -CAkey "$d/ca.key" -CAcreateserial \
  -days 365 -extfile "$d/san.ext" -out "$d/router.pem" 2>/dev/null
rm -f "$d/router.csr" "$d/san.ext" "$d/ca.srl"
