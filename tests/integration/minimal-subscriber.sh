#!/bin/sh
# integration.minimal_subscriber: the C subscriber of comms/README.md receives the test
# publisher's 30 HeadPoses (best effort on loopback: at least 25), each with its fields right.
# usage: minimal-subscriber.sh MINIMAL_SUBSCRIBER TEST_PUBLISHER CYCLONE_XML
set -u
sub=$1 pub=$2 xml=$3
out=$(mktemp /tmp/nasion-minimal-sub.XXXXXX)
CYCLONEDDS_URI=file://$xml "$sub" 73 25 20 >"$out" &
spid=$!
"$pub" poses "$xml" 73 || { echo "test_publisher failed"; kill $spid; exit 1; }
wait $spid
rc=$?
n=$(wc -l <"$out")
# pose(k) of TestPublisher.cpp: t = (10 + k, -5, 700) mm, valid unless k % 5 == 4 (LOST = 3).
bad=$(awk '{k=$2; v=(k%5!=4)?1:0; s=v?1:3;
  if ($3!=v || $4!=s || $5!=sprintf("%.4f",10+k) || $6!="-5.0000" || $7!="700.0000" || $12<=0) print}' "$out" | wc -l)
echo "minimal_subscriber: exit $rc, $n HeadPoses, $bad with wrong fields"
head -3 "$out"
rm -f "$out"
[ "$rc" -eq 0 ] && [ "$n" -ge 25 ] && [ "$bad" -eq 0 ]
