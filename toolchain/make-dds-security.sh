#!/usr/bin/env bash
# Makes the DDS Security material of a nasion installation (comms/README.md, "DDS Security"):
#
#   OUT_DIR/ca.pem, ca.key        the CA: identity CA and permissions CA (keep ca.key offline)
#   OUT_DIR/governance.xml|.p7s   encrypted, authenticated topics; no unauthenticated participant
#   OUT_DIR/permissions.xml|.p7s  one grant per identity (below), S/MIME-signed by the CA
#   OUT_DIR/box.pem, box.key      the box: the only publisher of the box's topics; reads commands
#   OUT_DIR/consumer.pem, .key    a navigator / operator console: reads every box topic, may
#                                 publish nasion/command only
#   OUT_DIR/observer.pem, .key    (--test) reads the box's topics, may publish nothing
#   OUT_DIR/rogue/                (--test) a complete set of its own (CA, governance, permissions,
#                                 intruder.pem/.key) that the box's CA never signed
#
# The box is configured with `dds.security.enabled: true`, `dds.security.dir: OUT_DIR` and
# `dds.security.identity: box`; a consumer with the same directory and its own identity. Nothing
# here is committed: the tests make a fresh set in TEST_TMPDIR. EC P-256 keys, SHA-256.
#
# Usage: toolchain/make-dds-security.sh [--test] [--days N] OUT_DIR
set -euo pipefail

test_ids=0
days=3650
while [[ $# -gt 1 ]]; do
  case "$1" in
    --test) test_ids=1; shift ;;
    --days) days="$2"; shift 2 ;;
    *) echo "make-dds-security.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
if [[ $# -ne 1 ]]; then
  echo "usage: make-dds-security.sh [--test] [--days N] OUT_DIR" >&2
  exit 2
fi
out="$1"
command -v openssl >/dev/null || { echo "make-dds-security.sh: openssl is not installed" >&2; exit 1; }
mkdir -p "$out"
out="$(cd "$out" && pwd)"
umask 077

# Domains 0..230: the highest Cyclone 0.10's access control parser accepts.
# The topics as comms/dds names them (Bus.cpp topicName): the box's own and their ROS 2 mirrors.
box_topics=(nasion/head_pose nasion/trigger_event nasion/device_status nasion/head_model
            rt/nasion/head_pose rt/nasion/pulse_pose rt/tf rt/diagnostics)
command_topic=nasion/command
org="/C=NL/O=nasion"

topics_xml() {
  local t
  for t in "$@"; do printf '            <topic>%s</topic>\n' "$t"; done
}

subject() {  # the subject name as Cyclone's access control compares it (as in the certificate)
  openssl x509 -in "$1" -noout -subject -nameopt RFC2253 | sed 's/^subject=//'
}

make_ca() {  # DIR CN
  openssl req -x509 -new -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -sha256 \
    -days "$days" -subj "$org/CN=$2" -keyout "$1/ca.key" -out "$1/ca.pem" 2>/dev/null
}

make_identity() {  # DIR NAME (signed by DIR/ca)
  local d="$1" n="$2"
  openssl req -new -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -sha256 \
    -subj "$org/CN=nasion-$n" -keyout "$d/$n.key" -out "$d/$n.csr" 2>/dev/null
  openssl x509 -req -sha256 -days "$days" -in "$d/$n.csr" -CA "$d/ca.pem" -CAkey "$d/ca.key" \
    -set_serial "0x$(openssl rand -hex 8)" -out "$d/$n.pem" 2>/dev/null
  rm -f "$d/$n.csr"
}

sign() {  # DIR FILE.xml -> FILE.p7s (S/MIME, as the DDS Security specification asks)
  openssl smime -sign -text -in "$1/$2.xml" -out "$1/$2.p7s" -signer "$1/ca.pem" \
    -inkey "$1/ca.key"
}

write_governance() {  # DIR
  cat >"$1/governance.xml" <<EOF
<?xml version="1.0" encoding="utf-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>230</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
}

grant() {  # DIR NAME "publish topics" "subscribe topics"
  local d="$1" n="$2"
  local -a pub sub
  read -r -a pub <<<"$3"
  read -r -a sub <<<"$4"
  cat <<EOF
    <grant name="$n">
      <subject_name>$(subject "$d/$n.pem")</subject_name>
      <validity>
        <not_before>$(date -u +%Y-%m-%dT%H:%M:%S -d '-1 day')</not_before>
        <not_after>$(date -u +%Y-%m-%dT%H:%M:%S -d "+$days days")</not_after>
      </validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>230</max></id_range></domains>
EOF
  if [[ ${#pub[@]} -gt 0 ]]; then
    printf '        <publish>\n          <topics>\n'
    topics_xml "${pub[@]}"
    printf '          </topics>\n        </publish>\n'
  fi
  if [[ ${#sub[@]} -gt 0 ]]; then
    printf '        <subscribe>\n          <topics>\n'
    topics_xml "${sub[@]}"
    printf '          </topics>\n        </subscribe>\n'
  fi
  cat <<EOF
      </allow_rule>
      <default>DENY</default>
    </grant>
EOF
}

write_permissions() {  # DIR then "NAME|PUBLISH|SUBSCRIBE" lines
  local d="$1" g name pub sub
  shift
  {
    cat <<EOF
<?xml version="1.0" encoding="utf-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
EOF
    for g in "$@"; do
      IFS='|' read -r name pub sub <<<"$g"
      grant "$d" "$name" "$pub" "$sub"
    done
    printf '  </permissions>\n</dds>\n'
  } >"$d/permissions.xml"
}

make_ca "$out" "nasion-ca"
make_identity "$out" box
make_identity "$out" consumer
grants=("box|${box_topics[*]}|$command_topic"
        "consumer|$command_topic|${box_topics[*]}")
if [[ $test_ids -eq 1 ]]; then
  make_identity "$out" observer
  grants+=("observer||${box_topics[*]}")
fi
write_governance "$out"
write_permissions "$out" "${grants[@]}"
sign "$out" governance
sign "$out" permissions

if [[ $test_ids -eq 1 ]]; then
  # An intruder with a complete, self-consistent set that the box's CA never signed: the same
  # topics allowed, so only authentication can keep it out.
  rogue="$out/rogue"
  mkdir -p "$rogue"
  make_ca "$rogue" "nasion-ca"
  make_identity "$rogue" intruder
  write_governance "$rogue"
  write_permissions "$rogue" "intruder|${box_topics[*]} $command_topic|${box_topics[*]} $command_topic"
  sign "$rogue" governance
  sign "$rogue" permissions
fi
chmod 0644 "$out"/*.pem "$out"/*.p7s "$out"/*.xml
echo "make-dds-security.sh: wrote $out (identities: box consumer$([[ $test_ids -eq 1 ]] && echo ' observer rogue/intruder'))"
