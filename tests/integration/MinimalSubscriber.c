/* The smallest consumer of nasion's head pose: plain C on Cyclone DDS (Debian cyclonedds-dev),
 * with the types generated from the box's IDL by idlc, as an integrator would write it
 * (comms/README.md, "Integrating"). Prints one line per HeadPose:
 *   seq capture_sequence valid status tx_mm ty_mm tz_mm qw qx qy qz host_wall_ns
 * and exits 0 once N samples arrived, 1 on timeout.
 * usage: minimal_subscriber DOMAIN N TIMEOUT_S   (CYCLONEDDS_URI selects the network profile) */
#include <stdio.h>
#include <stdlib.h>

#include "Nasion.h" /* idlc -x final comms/idl/Nasion.idl */
#include "dds/dds.h"

int main(int argc, char** argv) {
  if (argc != 4) {
    fprintf(stderr, "usage: %s DOMAIN N TIMEOUT_S\n", argv[0]);
    return 2;
  }
  const dds_domainid_t domain = (dds_domainid_t)strtoul(argv[1], NULL, 10);
  const long want = strtol(argv[2], NULL, 10);
  const dds_time_t deadline = dds_time() + DDS_SECS(strtol(argv[3], NULL, 10));

  const dds_entity_t participant = dds_create_participant(domain, NULL, NULL);
  if (participant < 0) {
    fprintf(stderr, "dds_create_participant: %s\n", dds_strretcode(-participant));
    return 1;
  }
  const dds_entity_t topic =
      dds_create_topic(participant, &nasion_msg_HeadPose_desc, "nasion/head_pose", NULL, NULL);
  /* A reader QoS that matches the box's writer: best effort, keep last 1, volatile. A reliable
   * reader would not match a best-effort writer. */
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
  dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
  const dds_entity_t reader = dds_create_reader(participant, topic, qos, NULL);
  dds_delete_qos(qos);
  if (topic < 0 || reader < 0) {
    fprintf(stderr, "reader: %s\n", dds_strretcode(-(topic < 0 ? topic : reader)));
    return 1;
  }

  nasion_msg_HeadPose sample; /* fixed size: the types are bounded, nothing to free */
  void* samples[1] = {&sample};
  dds_sample_info_t info;
  long got = 0;
  while (got < want && dds_time() < deadline) {
    const dds_return_t n = dds_take(reader, samples, &info, 1, 1);
    if (n < 0) {
      fprintf(stderr, "dds_take: %s\n", dds_strretcode(-n));
      break;
    }
    if (n == 0 || !info.valid_data) {
      dds_sleepfor(DDS_MSECS(2));
      continue;
    }
    printf("%llu %llu %d %d %.4f %.4f %.4f %.9f %.9f %.9f %.9f %lld\n",
           (unsigned long long)sample.seq, (unsigned long long)sample.capture_sequence,
           sample.valid ? 1 : 0, (int)sample.status, sample.t_mm[0], sample.t_mm[1], sample.t_mm[2],
           sample.q_wxyz[0], sample.q_wxyz[1], sample.q_wxyz[2], sample.q_wxyz[3],
           (long long)sample.host_wall_ns);
    fflush(stdout);
    ++got;
  }
  dds_delete(participant);
  return got >= want ? 0 : 1;
}
