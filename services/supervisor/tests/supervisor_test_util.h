#pragma once
// Shared by the supervisor's service-level tests: the request round trip and
// the pipeline's bring-up (every service a separate process on the test's
// private domain, the simulator behind imaging).
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "semvs/testing/harness.h"

namespace semvs::testing {

using SupClient = dds::Client<msg::SupervisorRequest, msg::SupervisorReply>;

// Sends a request; returns the final reply (after ACCEPTED).
inline Result<msg::SupervisorReply> RunToEnd(SupClient& c, msg::SupervisorRequest req, std::chrono::seconds timeout) {
  uint64_t id = 0;
  auto r = c.Call(req, 20s, &id);
  while (r.ok() && r->status().code() == msg::REPLY_ACCEPTED) r = c.WaitReply(id, timeout);
  return r;
}

// A POSITION request from `offset` (moved to first).
inline msg::SupervisorRequest Position(const Pose6& offset, msg::SupervisorMode mode = msg::SUP_MODE_UNSET,
                                       bool coarse = false, msg::SupervisorLaw law = msg::SUP_LAW_UNSET) {
  msg::SupervisorRequest req;
  req.kind(msg::SUP_POSITION);
  req.move_to_start(true);
  req.start_offset(dds::ToMsg(offset));
  req.mode(mode);
  req.coarse(coarse);
  req.law(law);
  return req;
}

// The final error is within these bounds (µm, µm, degrees).
inline void ExpectWithin(const Pose6& e, double xy_um, double z_um, double rz_deg) {
  EXPECT_LT(std::abs(e.x_um), xy_um);
  EXPECT_LT(std::abs(e.y_um), xy_um);
  EXPECT_LT(std::abs(e.z_um), z_um);
  EXPECT_LT(std::abs(e.rz_rad), rz_deg * kDegToRad);
}

// Starts stage, imaging (thesis-sem-1000x), dfd, servo, then the supervisor
// with `extra` options; fatal failure if one does not come up.
inline void StartPipeline(ServiceTest& t, const std::vector<std::string>& extra = {}) {
  for (const char* s : {"stage", "imaging", "dfd", "servo"}) {
    std::vector<std::string> args;
    if (std::string(s) == "imaging") args = {"--scenario", "thesis-sem-1000x"};
    Process& p = t.Start(s, args);
    ASSERT_TRUE(t.WaitHealthy(s, 60s)) << p.Log();
  }
  std::vector<std::string> args = {"--set", "report_dir=" + t.log_dir(), "--set", "max_iterations=120"};
  args.insert(args.end(), extra.begin(), extra.end());
  Process& sup = t.Start("supervisor", args);
  ASSERT_TRUE(t.WaitHealthy("supervisor", 60s)) << sup.Log();
}

}  // namespace semvs::testing
