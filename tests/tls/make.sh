#!/usr/bin/env bash
# Makes the test TLS files of this folder (committed; valid for 100 years): a CA, a server
# certificate it signs for 127.0.0.1, ::1 and localhost, and a second CA that signed nothing
# (a client trusting only it must refuse the server). Only tests use them.
#   tests/tls/make.sh
set -euo pipefail
cd "$(dirname "$0")"
days=36500
openssl req -x509 -newkey rsa:2048 -nodes -keyout ca.key -out ca.pem -days $days \
  -subj "/CN=hetuav test CA" -addext "basicConstraints=critical,CA:TRUE" 2>/dev/null
openssl req -newkey rsa:2048 -nodes -keyout server.key -out server.csr \
  -subj "/CN=localhost" 2>/dev/null
openssl x509 -req -in server.csr -CA ca.pem -CAkey ca.key -CAcreateserial -out server.pem \
  -days $days -extfile <(printf 'subjectAltName=IP:127.0.0.1,IP:::1,DNS:localhost\nextendedKeyUsage=serverAuth\n') 2>/dev/null
openssl req -x509 -newkey rsa:2048 -nodes -keyout other-ca.key -out other-ca.pem -days $days \
  -subj "/CN=another CA" -addext "basicConstraints=critical,CA:TRUE" 2>/dev/null
rm -f server.csr ca.srl ca.key other-ca.key
