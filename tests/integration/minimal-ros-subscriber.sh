#!/bin/sh
# integration.minimal_ros_subscriber: the ROS 2 consumer built from the ROS 2 IDL alone
# (comms/README.md, "Integrating") receives the ROS mirror of the test publisher's 30 HeadPoses:
# the 24 valid ones (every fifth is invalid and not mirrored), in metres in frame nasion_ref,
# stamped with the poses' wall-clock time; at least 20 of them (the writer may see the reader
# match a moment before the reader sees the writer, and the first samples then go nowhere).
# usage: minimal-ros-subscriber.sh MINIMAL_ROS_SUBSCRIBER TEST_PUBLISHER CYCLONE_XML
set -u
sub=$1 pub=$2 xml=$3
out=$(mktemp /tmp/nasion-minimal-ros.XXXXXX)
CYCLONEDDS_URI=file://$xml "$sub" 74 20 20 >"$out" &
spid=$!
sleep 0.5  # reliable and volatile: the reader must be there before the first pose
"$pub" ros-poses "$xml" 74 || { echo "test_publisher failed"; kill $spid; exit 1; }
wait $spid
rc=$?
n=$(wc -l <"$out")
# pose(k) of TestPublisher.cpp: t = (10 + k, -5, 700) mm -> (0.01 + k/1000, -0.005, 0.7) m.
bad=$(awk '{ if ($1 < 1600000000 || $3 != "nasion_ref" || $5 != "-0.0050000" || $6 != "0.7000000") print }' "$out" | wc -l)
echo "minimal_ros_subscriber: exit $rc, $n PoseWithCovarianceStamped, $bad with wrong fields"
head -3 "$out"
rm -f "$out"
[ "$rc" -eq 0 ] && [ "$n" -ge 20 ] && [ "$bad" -eq 0 ]
