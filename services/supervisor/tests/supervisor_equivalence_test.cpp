// One loop, two ports: the same scenario run by the service (every service
// a separate process, real DDS) and in-process (SimIo: renderer + cores +
// the stage core) must take the law through the same stage sequence and end
// within noise of each other. Step mode (semvs-imaging renders a frame at
// its scan-start pose, the in-process scan renders motion during the scan:
// continuous runs differ by design), no height map (the service's servo has
// none), the same start offset; noise seeds differ.
#include <cstdio>
#include <vector>

#include "sim/sim_position.h"
#include "supervisor_test_util.h"

namespace semvs::testing {
namespace {

using supervisor::Stage;

std::vector<Stage> FromMsg(const std::vector<msg::SupervisorStage>& s) {
  std::vector<Stage> out;
  for (msg::SupervisorStage m : s) out.push_back(static_cast<Stage>(static_cast<int>(m)));
  return out;
}

std::string Names(const std::vector<Stage>& s) {
  std::string out;
  for (Stage x : s) out += std::string(out.empty() ? "" : " -> ") + supervisor::ToString(x);
  return out;
}

TEST(SupervisorEquivalence, ServiceAndInProcessRunsTakeTheSameStagesToTheSameGoal) {
  ServiceTest t;
  StartPipeline(t);
  if (HasFatalFailure()) return;
  SupClient c(t.participant(), dds::topics::kSupervisorRequest);
  msg::SupervisorRequest req;
  req.kind(msg::SUP_TEACH);
  auto taught = RunToEnd(c, req, 180s);
  ASSERT_TRUE(taught.ok()) << taught.status().ToString();
  const Pose6 offset{3, -2, 20, 0, 0, 1.0 * kDegToRad};
  auto svc = RunToEnd(c, Position(offset, msg::SUP_MODE_STEP), 300s);
  ASSERT_TRUE(svc.ok()) << svc.status().ToString();
  ASSERT_TRUE(svc->converged()) << svc->status().message();

  supervisor::SimPositionOptions o;
  o.scenario = "thesis-sem-1000x";
  o.override_start = true;
  o.start_offset = offset;
  o.hybrid.max_iterations = 120;  // as StartPipeline sets the service's
  auto sim = supervisor::RunSimPosition(o);
  ASSERT_TRUE(sim.ok()) << sim.status().ToString();
  ASSERT_TRUE(sim->converged) << sim->final_stage;

  std::vector<Stage> in_process;
  for (const auto& v : sim->stages) in_process.push_back(v.stage);
  const std::vector<Stage> service = FromMsg(svc->stages());
  EXPECT_EQ(service, in_process) << "service: " << Names(service) << "\nin-process: " << Names(in_process);
  ASSERT_EQ(svc->stage_first_iteration().size(), service.size());
  EXPECT_EQ(svc->stage_first_iteration().back(), svc->iterations());

  // Within noise: both at the figures, and near each other.
  const Pose6 es = dds::FromMsg(svc->final_error());
  const Pose6& ei = sim->final_error;
  ExpectWithin(es, 0.1, 2.0, 0.005);
  ExpectWithin(ei, 0.1, 2.0, 0.005);
  const int di = static_cast<int>(svc->iterations()) - sim->iterations;
  EXPECT_LE(std::abs(di), std::max(10, sim->iterations / 2)) << "iterations differ by more than noise";
  std::printf("service:    %s, %u iterations, final x %.4f y %.4f z %.3f um rz %.5f deg\n", Names(service).c_str(),
              svc->iterations(), es.x_um, es.y_um, es.z_um, es.rz_rad / kDegToRad);
  std::printf("in-process: %s, %d iterations, final x %.4f y %.4f z %.3f um rz %.5f deg\n", Names(in_process).c_str(),
              sim->iterations, ei.x_um, ei.y_um, ei.z_um, ei.rz_rad / kDegToRad);
}

}  // namespace
}  // namespace semvs::testing
