#!/usr/bin/env bash
# A test PKI for Tandem's mutual TLS (docs/deploy.md). Not for production keys.
#
#   deploy/tls/make-test-certs.sh [OUT_DIR] [ROUTER_NAME_OR_IP ...]
#
# Writes into OUT_DIR (default: certs), PEM, keys EC P-256 PKCS#8:
#   ca.pem, ca-key.pem               the deployment's CA
#   ROLE.pem, ROLE-key.pem           ROLE = router leader follower simhost, CN = ROLE
#   stranger.pem, stranger-key.pem   signed by the CA, CN not a role (gets no rights)
#   twocn.pem, twocn-key.pem         signed by the CA, two CNs: leader, then mallory (refused)
#   rogue-ca.pem, intruder.pem, intruder-key.pem   another CA and a certificate it signed
# The router's certificate names localhost, 127.0.0.1, ::1 and "router", plus each
# ROUTER_NAME_OR_IP given: clients check that it names the host they dial.
set -euo pipefail
OUT="${1:-certs}"
shift || true
DAYS=825
mkdir -p "$OUT"
cd "$OUT"

newkey() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1" 2>/dev/null; }

make_ca() { # basename common-name
  newkey "$1-key.pem"
  openssl req -x509 -new -key "$1-key.pem" -sha256 -days 3650 -subj "/O=Tandem Test/CN=$2" \
    -addext "basicConstraints=critical,CA:TRUE" \
    -addext "keyUsage=critical,keyCertSign,cRLSign" \
    -addext "subjectKeyIdentifier=hash" -out "$1.pem"
}

make_leaf() { # role ca-basename subject-alt-names [subject]
  newkey "$1-key.pem"
  openssl req -new -key "$1-key.pem" -subj "${4:-/O=Tandem Test/CN=$1}" -out "$1.csr"
  cat >"$1.ext" <<EOF
basicConstraints=critical,CA:FALSE
keyUsage=critical,digitalSignature
extendedKeyUsage=serverAuth,clientAuth
subjectKeyIdentifier=hash
authorityKeyIdentifier=keyid,issuer
subjectAltName=$3
EOF
  openssl x509 -req -in "$1.csr" -CA "$2.pem" -CAkey "$2-key.pem" -CAcreateserial \
    -days "$DAYS" -sha256 -extfile "$1.ext" -out "$1.pem" 2>/dev/null
  rm -f "$1.csr" "$1.ext"
}

make_ca ca "Tandem Test CA"
make_ca rogue-ca "Rogue CA"
router_names="DNS:router,DNS:localhost,IP:127.0.0.1,IP:0:0:0:0:0:0:0:1"
for name in "$@"; do
  if [[ "$name" =~ ^[0-9.]+$ || "$name" == *:* ]]; then
    router_names+=",IP:$name"
  else
    router_names+=",DNS:$name"
  fi
done
make_leaf router ca "$router_names"
for role in leader follower simhost stranger; do make_leaf "$role" ca "DNS:$role"; done
make_leaf twocn ca "DNS:twocn" "/O=Tandem Test/CN=leader/CN=mallory"
make_leaf intruder rogue-ca "DNS:intruder"
rm -f ./*.srl rogue-ca-key.pem
chmod 600 ./*-key.pem
for role in router leader follower simhost; do openssl verify -CAfile ca.pem "$role.pem" >/dev/null; done
echo "test certificates in $(pwd)"
