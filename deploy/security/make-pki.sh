#!/usr/bin/env bash
# The keys of a secured run (DDS Security: PKI-DH authentication, Access-Permissions, AES-GCM-GMAC
# encryption), made with openssl alone. See the README's "Security" section.
#
#   make-pki.sh --out DIR --drones N [--days D]
#       a new PKI in DIR (which must not exist): an identity CA and a permissions CA, the signed
#       governance, and for the referee and drones 0..N-1 a certificate, its key and its signed
#       permissions (drone K may publish state, region and trajectory in partition "droneK" only;
#       only the referee may publish the mission status, in partition "referee").
#   make-pki.sh --out DIR --member NAME [--days D | --expired]
#       one more member (referee, droneK) signed by DIR's CAs; --expired makes a certificate
#       whose validity ended in 2021 (for tests of the refusal).
#   make-pki.sh --bundle DIR --to OUT NAME...
#       what one host of a multi-host run needs: the public files of DIR and the named members'
#       keys, nothing else (no CA key, no other member's key).
#
# Layout of DIR:
#   identity_ca.pem permissions_ca.pem governance.p7s    public, every host
#   ca/                                                  the CAs' keys: stay with the operator
#   members/NAME/cert.pem key.pem permissions.p7s        one member's identity: its host only
set -euo pipefail

usage() { sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'; }
die() { echo "make-pki: $*" >&2; exit 2; }

out="" bundle="" to="" member="" drones="" days=365 expired=0
names=()
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out="${2:?--out needs a folder}"; shift 2 ;;
    --drones) drones="${2:?--drones needs a count}"; shift 2 ;;
    --days) days="${2:?--days needs a number}"; shift 2 ;;
    --member) member="${2:?--member needs a name}"; shift 2 ;;
    --expired) expired=1; shift ;;
    --bundle) bundle="${2:?--bundle needs a folder}"; shift 2 ;;
    --to) to="${2:?--to needs a folder}"; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    -*) die "unknown option $1 (see --help)" ;;
    *) names+=("$1"); shift ;;
  esac
done
command -v openssl >/dev/null || die "needs openssl (apt-get install openssl)"
[[ "$days" =~ ^[0-9]+$ ]] && [ "$days" -ge 1 ] || die "--days $days: a whole number >= 1"

check_name() {
  [[ "$1" =~ ^(referee|drone[0-9]+)$ ]] || die "member '$1': must be 'referee' or 'droneK'"
}

# XML dateTime (UTC) of an openssl date such as "Dec 17 19:00:00 2026 GMT".
xml_date() { date -u -d "$1" +%Y-%m-%dT%H:%M:%S; }

# The topics a member may publish, and in which partition (one <publish> block of XML).
publish_rule() {
  case "$1" in
    referee) topics="<topic>sprr/mission</topic>"; partition=referee ;;
    *) topics="<topic>sprr/state</topic><topic>sprr/region</topic><topic>sprr/trajectory</topic>"
       partition="$1" ;;
  esac
  echo "        <publish><topics>$topics</topics><partitions><partition>$partition</partition></partitions></publish>"
}

# openssl ca's configuration for the identity CA of $1 (a database in $1/ca).
ca_config() {
  cat > "$1/ca/identity.cnf" <<EOF
[ ca ]
default_ca = identity
[ identity ]
dir = $1/ca
database = \$dir/index.txt
serial = \$dir/serial
new_certs_dir = \$dir/issued
certificate = $1/identity_ca.pem
private_key = \$dir/identity_ca_key.pem
default_md = sha256
policy = any
unique_subject = no
copy_extensions = none
[ any ]
organizationName = supplied
commonName = supplied
EOF
}

# A member's key, certificate (signed by the identity CA) and signed permissions.
make_member() {
  local dir="$1" name="$2" m="$1/members/$2"
  check_name "$name"
  [ -e "$m" ] && die "member $name already exists in $dir"
  mkdir -p "$m"
  openssl ecparam -name prime256v1 -genkey -noout -out "$m/key.pem" 2>/dev/null
  chmod 600 "$m/key.pem"
  openssl req -new -key "$m/key.pem" -subj "/O=sprr/CN=$name" -out "$m/req.pem"
  local validity=(-days "$days")
  [ "$expired" = 1 ] && validity=(-startdate 20200101000000Z -enddate 20210101000000Z)
  openssl ca -batch -notext -config "$dir/ca/identity.cnf" "${validity[@]}" -in "$m/req.pem" \
    -out "$m/cert.pem" 2>/dev/null || die "openssl ca could not sign $name's certificate"
  rm -f "$m/req.pem"
  local from to_date
  from=$(xml_date "$(openssl x509 -in "$m/cert.pem" -noout -startdate | cut -d= -f2)")
  to_date=$(xml_date "$(openssl x509 -in "$m/cert.pem" -noout -enddate | cut -d= -f2)")
  cat > "$m/permissions.xml" <<EOF
<?xml version="1.0" encoding="utf-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-Security/20170801/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$name">
      <subject_name>CN=$name,O=sprr</subject_name>
      <validity><not_before>$from</not_before><not_after>$to_date</not_after></validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>232</max></id_range></domains>
$(publish_rule "$name")
        <subscribe><topics><topic>sprr/*</topic></topics><partitions><partition>drone*</partition><partition>referee</partition></partitions></subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
  sign "$dir" "$m/permissions.xml" "$m/permissions.p7s"
}

# S/MIME signature of a document by the permissions CA (what Access-Permissions reads).
sign() {
  openssl smime -sign -in "$2" -text -out "$3" -signer "$1/permissions_ca.pem" \
    -inkey "$1/ca/permissions_ca_key.pem" || die "cannot sign $2"
}

# A self-signed CA: key in ca/, certificate in the folder.
make_ca() {
  local dir="$1" name="$2"
  openssl ecparam -name prime256v1 -genkey -noout -out "$dir/ca/${name}_key.pem" 2>/dev/null
  chmod 600 "$dir/ca/${name}_key.pem"
  openssl req -new -x509 -sha256 -days "$((days + 1))" -key "$dir/ca/${name}_key.pem" \
    -subj "/O=sprr/CN=sprr $name" -out "$dir/$name.pem"
}

# Every sample's payload is encrypted and authenticated (AES-GCM with the writer's key), and
# discovery and liveliness too, so nobody without a member's keys can read a sample, forge one
# or change what a writer announces (its partition). The submessages around a payload are not
# signed (metadata NONE): a replayed or reordered payload is the receivers' gate's to refuse
# (stale stamp or sequence). Signing them too (metadata SIGN) cost 2.6x the CPU of the network
# traffic instead of 2.0x, and 0.60 ms of state latency instead of 0.50 ms (sprr_bench
# --stage dds_security).
make_governance() {
  cat > "$1/governance.xml" <<'EOF'
<?xml version="1.0" encoding="utf-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="omg_shared_ca_domain_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>232</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>sprr/*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>NONE</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
  sign "$1" "$1/governance.xml" "$1/governance.p7s"
}

if [ -n "$bundle" ]; then
  [ -n "$to" ] || die "--bundle needs --to OUT"
  [ ${#names[@]} -gt 0 ] || die "--bundle needs the members to include (e.g. drone0 drone1)"
  for f in identity_ca.pem permissions_ca.pem governance.p7s; do
    [ -f "$bundle/$f" ] || die "$bundle/$f: missing (not a PKI made by make-pki.sh?)"
  done
  mkdir -p "$to/members"
  cp "$bundle/identity_ca.pem" "$bundle/permissions_ca.pem" "$bundle/governance.p7s" "$to/"
  for n in "${names[@]}"; do
    check_name "$n"
    [ -d "$bundle/members/$n" ] || die "$bundle/members/$n: no such member"
    mkdir -p "$to/members/$n"
    cp -p "$bundle/members/$n/cert.pem" "$bundle/members/$n/key.pem" \
      "$bundle/members/$n/permissions.p7s" "$to/members/$n/"
  done
  echo "make-pki: $to holds the public files and ${names[*]}"
  exit 0
fi

[ -n "$out" ] || { usage >&2; exit 2; }
if [ -n "$member" ]; then
  [ -f "$out/ca/identity.cnf" ] || die "$out: not a PKI made by make-pki.sh (no ca/identity.cnf)"
  make_member "$out" "$member"
  echo "make-pki: $out/members/$member"
  exit 0
fi

[[ "$drones" =~ ^[0-9]+$ ]] && [ "$drones" -ge 1 ] && [ "$drones" -le 64 ] ||
  die "--drones '$drones': a count 1..64"
[ -e "$out" ] && die "$out already exists; a PKI is never overwritten"
mkdir -p "$out/ca/issued"
chmod 700 "$out/ca"
touch "$out/ca/index.txt"
echo 01 > "$out/ca/serial"
out=$(cd "$out" && pwd)
make_ca "$out" identity_ca
make_ca "$out" permissions_ca
ca_config "$out"
make_governance "$out"
make_member "$out" referee
for ((k = 0; k < drones; ++k)); do make_member "$out" "drone$k"; done
echo "make-pki: $out: referee and drones 0..$((drones - 1)), valid $days days"
