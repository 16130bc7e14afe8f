/* A participant of another DDS vendor (Eclipse Cyclone DDS 0.10, C API) with
 * no credentials, built from the project's idl/Stage.idl: what a stray or
 * hostile program on the lab network would run.
 *
 *   semvs_cyclone_stage_peer DOMAIN LISTEN_S MOVE_X_UM
 *
 * For LISTEN_S seconds it reads rt/semvs/stage/state and, every 250 ms,
 * sends a relative move of MOVE_X_UM on rt/semvs/stage/command_request (QoS
 * as the project's "command" class). Prints one JSON line:
 *   {"states":N,"state_writers_matched":A,"command_readers_matched":B,"moves_sent":M,"last_x_um":X}
 * Loopback only: the test sets CYCLONEDDS_URI (127.0.0.1, no multicast). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dds/dds.h"
#include "StageRos.h"

static dds_entity_t MakeStateReader(dds_entity_t participant) {
  dds_entity_t topic = dds_create_topic(participant, &semvs_msg_dds__StageState__desc, "rt/semvs/stage/state", NULL, NULL);
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(qos, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
  dds_entity_t reader = dds_create_reader(participant, topic, qos, NULL);
  dds_delete_qos(qos);
  return reader;
}

static dds_entity_t MakeCommandWriter(dds_entity_t participant) {
  dds_entity_t topic = dds_create_topic(participant, &semvs_msg_dds__StageCommand__desc,
                                        "rt/semvs/stage/command_request", NULL, NULL);
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 10);
  dds_qset_liveliness(qos, DDS_LIVELINESS_AUTOMATIC, DDS_SECS(1));  /* the stage's reader asks for 1 s */
  dds_qset_lifespan(qos, DDS_SECS(10));
  dds_entity_t writer = dds_create_writer(participant, topic, qos, NULL);
  dds_delete_qos(qos);
  return writer;
}

int main(int argc, char** argv) {
  if (argc != 4) {
    fprintf(stderr, "usage: %s DOMAIN LISTEN_S MOVE_X_UM\n", argv[0]);
    return 2;
  }
  const dds_domainid_t domain = (dds_domainid_t)atoi(argv[1]);
  const double listen_s = atof(argv[2]);
  const double move_x_um = atof(argv[3]);
  dds_entity_t participant = dds_create_participant(domain, NULL, NULL);
  if (participant < 0) {
    fprintf(stderr, "dds_create_participant: %s\n", dds_strretcode(-participant));
    return 1;
  }
  dds_entity_t reader = MakeStateReader(participant);
  dds_entity_t writer = MakeCommandWriter(participant);
  dds_entity_t waitset = dds_create_waitset(participant);
  dds_entity_t readcond = dds_create_readcondition(reader, DDS_ANY_STATE);
  dds_waitset_attach(waitset, readcond, 0);

  int states = 0, moves = 0;
  double last_x_um = 0;
  const dds_time_t end = dds_time() + (dds_duration_t)(listen_s * 1e9);
  dds_time_t next_move = dds_time();
  while (dds_time() < end) {
    dds_waitset_wait(waitset, NULL, 0, DDS_MSECS(50));  /* wakes on data or after 50 ms */
    void* samples[1] = {NULL};
    dds_sample_info_t info[1];
    int n;
    while ((n = dds_take(reader, samples, info, 1, 1)) > 0) {
      if (info[0].valid_data) {
        ++states;
        last_x_um = ((semvs_msg_dds__StageState_*)samples[0])->pose.x_um;
      }
      dds_return_loan(reader, samples, n);
    }
    if (dds_time() >= next_move) {
      semvs_msg_dds__StageCommand_ cmd;
      memset(&cmd, 0, sizeof cmd);
      cmd.id.request_id = (uint64_t)(1000 + moves);
      cmd.id.requester = "cyclone-peer";
      cmd.kind = semvs_msg_dds__STAGE_MOVE_RELATIVE;
      cmd.target.x_um = move_x_um;
      if (dds_write(writer, &cmd) == DDS_RETCODE_OK) ++moves;
      next_move += DDS_MSECS(250);
    }
  }
  dds_subscription_matched_status_t sm;
  dds_publication_matched_status_t pm;
  dds_get_subscription_matched_status(reader, &sm);
  dds_get_publication_matched_status(writer, &pm);
  printf("{\"states\":%d,\"state_writers_matched\":%u,\"command_readers_matched\":%u,\"moves_sent\":%d,"
         "\"last_x_um\":%.3f}\n",
         states, sm.total_count, pm.total_count, moves, last_x_um);
  fflush(stdout);
  dds_delete(participant);
  return 0;
}
