// Service-level tests of semvs-autofocus: a real semvs-autofocus process on a
// private domain, driving an imaging stand-in that lives in this test process
// and speaks only the Imaging.idl topics (command, grab, frame), rendering
// with the simulator core (semvs::sim::Microscope). Waits on replies and
// samples with timeouts, never on sleeps.
#include <gtest/gtest.h>

#include <atomic>
#include <mutex>
#include <thread>

#include "Autofocus.h"
#include "AutofocusPubSubTypes.h"
#include "Imaging.h"
#include "ImagingPubSubTypes.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/dispatcher.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "semvs/imaging/sim.h"
#include "semvs/testing/harness.h"

namespace semvs::autofocus {
namespace {

using namespace std::chrono_literals;
using AfClient = dds::Client<msg::AutofocusRequest, msg::AutofocusReply>;

// Imaging stand-in: COLUMN_SET_WORKING_DISTANCE moves the (simulated) focus,
// a grab renders one frame at the effective WD and publishes it with the
// grab's request id.
class ImagingStandIn {
 public:
  ImagingStandIn(dds::Participant& p, const std::string& scenario, double start_wd_mm)
      : scope_(Load(scenario)) {
    column_ = scope_.scenario().column;
    column_.width = column_.height = 256;
    column_.working_distance_mm = start_wd_mm;
    frames_ = p.MakeWriter<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
    command_ = std::make_unique<dds::Server<msg::ColumnCommand, msg::ColumnReply>>(
        p, dispatcher_, dds::topics::kImagingCommand,
        [this](const msg::ColumnCommand& c, msg::ColumnReply* rep) {
          SEMVS_THROW_UNLESS(c.kind() == msg::COLUMN_SET_WORKING_DISTANCE, "stand-in: WD only");
          SEMVS_THROW_UNLESS(c.value() > 1 && c.value() < 50, "WD out of range");
          std::lock_guard<std::mutex> lock(mu_);
          column_.working_distance_mm = c.value();
          ++wd_commands_;
          rep->state().working_distance_mm(c.value());
        });
    grab_ = std::make_unique<dds::Server<msg::GrabRequest, msg::ColumnReply>>(
        p, dispatcher_, dds::topics::kImagingGrab, [this](const msg::GrabRequest& g, msg::ColumnReply*) {
          sim::ColumnState col;
          {
            std::lock_guard<std::mutex> lock(mu_);
            col = column_;
          }
          const sim::SimImage img = scope_.Render(scope_.scenario().goal_pose, col, ++seed_);
          msg::Frame m = dds::ToMsg(img.frame);
          m.request_id(g.id().request_id());
          m.working_distance_mm(col.working_distance_mm);
          frames_->Write(m);
        });
    thread_ = std::thread([this] { dispatcher_.Run(); });
  }
  ~ImagingStandIn() {
    dispatcher_.Stop();
    thread_.join();
  }
  double wd_mm() {
    std::lock_guard<std::mutex> lock(mu_);
    return column_.working_distance_mm;
  }
  int wd_commands() {
    std::lock_guard<std::mutex> lock(mu_);
    return wd_commands_;
  }
  double true_wd_mm() const { return scope_.InFocusWorkingDistanceMm(scope_.scenario().goal_pose); }
  double dof_um() const {
    sim::ColumnState c = column_;
    c.working_distance_mm = true_wd_mm();
    return scope_.DepthOfFieldUm(c);
  }

 private:
  static sim::Microscope Load(const std::string& name) { return sim::Microscope(sim::LoadScenario(name)); }
  sim::Microscope scope_;
  sim::ColumnState column_;
  std::mutex mu_;
  int wd_commands_ = 0;
  uint64_t seed_ = 0;
  dds::Dispatcher dispatcher_;
  std::unique_ptr<dds::Writer<msg::Frame>> frames_;
  std::unique_ptr<dds::Server<msg::ColumnCommand, msg::ColumnReply>> command_;
  std::unique_ptr<dds::Server<msg::GrabRequest, msg::ColumnReply>> grab_;
  std::thread thread_;
};

msg::AutofocusRequest Request(const std::string& method) {
  msg::AutofocusRequest r;
  r.method(method);
  r.wd_min_mm(9.0);
  r.wd_max_mm(11.0);
  return r;
}

// Takes progress samples of `id` until the predicate holds or the timeout.
template <typename Pred>
std::vector<msg::AutofocusProgress> CollectProgress(dds::Reader<msg::AutofocusProgress>& r, uint64_t id,
                                                    std::chrono::milliseconds timeout, Pred done) {
  std::vector<msg::AutofocusProgress> out;
  const auto deadline = dds::Clock::now() + timeout;
  msg::AutofocusProgress p;
  while (dds::Clock::now() < deadline && !done(out)) {
    if (r.WaitTake(&p, 100ms) && p.request_id() == id) out.push_back(p);
  }
  return out;
}

TEST(AutofocusService, RequestProgressReplyConvergesOnTheSimulator) {
  testing::ServiceTest t;
  auto& svc = t.Start("autofocus");
  ASSERT_TRUE(t.WaitHealthy("autofocus")) << svc.Log();
  ImagingStandIn imaging(t.participant(), "calibration-rig", 10.35);
  auto progress = t.participant().MakeReader<msg::AutofocusProgress>(dds::topics::kAutofocusProgress,
                                                                    dds::qos::kCommand);
  AfClient client(t.participant(), dds::topics::kAutofocusRequest);
  ASSERT_TRUE(progress->WaitForMatch(1, 10s));
  uint64_t id = 0;
  auto accepted = client.Call(Request("closed-loop"), 10s, &id);
  ASSERT_TRUE(accepted.ok()) << accepted.status().ToString() << svc.Log();
  EXPECT_EQ(accepted->status().code(), msg::REPLY_ACCEPTED);
  auto final_rep = client.WaitReply(id, 120s);
  ASSERT_TRUE(final_rep.ok()) << final_rep.status().ToString() << svc.Log();
  EXPECT_EQ(final_rep->status().code(), msg::REPLY_OK) << final_rep->status().message();
  const auto prog = CollectProgress(*progress, id, 5s, [&](const auto& v) {
    return v.size() >= final_rep->images();
  });
  EXPECT_EQ(prog.size(), final_rep->images());
  for (size_t i = 0; i < prog.size(); ++i) EXPECT_EQ(prog[i].images(), i + 1);
  const double err_um = std::abs(imaging.wd_mm() - imaging.true_wd_mm()) * 1e3;
  EXPECT_LT(err_um, 0.25 * imaging.dof_um()) << "final " << imaging.wd_mm();
  EXPECT_NEAR(final_rep->working_distance_mm(), imaging.wd_mm(), 1e-9);
  EXPECT_LE(final_rep->images(), 15u);
  EXPECT_GT(final_rep->confidence(), 0.5);
  EXPECT_GT(final_rep->time_s(), 0.0);
  EXPECT_EQ(svc.Stop(), 0) << svc.Log();
}

TEST(AutofocusService, TexturelessSceneIsRefusedAndTheColumnIsNotMoved) {
  testing::ServiceTest t;
  auto& svc = t.Start("autofocus");
  ASSERT_TRUE(t.WaitHealthy("autofocus")) << svc.Log();
  ImagingStandIn imaging(t.participant(), "textureless", 10.2);
  AfClient client(t.participant(), dds::topics::kAutofocusRequest);
  uint64_t id = 0;
  auto accepted = client.Call(Request("closed-loop"), 10s, &id);
  ASSERT_TRUE(accepted.ok()) << accepted.status().ToString();
  auto final_rep = client.WaitReply(id, 60s);
  ASSERT_FALSE(final_rep.ok());
  EXPECT_EQ(final_rep.status().code(), StatusCode::kRefused);
  EXPECT_NE(final_rep.status().message().find("texture-less"), std::string::npos) << final_rep.status().message();
  EXPECT_EQ(imaging.wd_commands(), 0);
  EXPECT_DOUBLE_EQ(imaging.wd_mm(), 10.2);
  EXPECT_EQ(svc.Stop(), 0) << svc.Log();
}

TEST(AutofocusService, CancelMidRunLeavesTheColumnAtTheBestWdAndRepliesCancelled) {
  testing::ServiceTest t;
  auto& svc = t.Start("autofocus");
  ASSERT_TRUE(t.WaitHealthy("autofocus")) << svc.Log();
  ImagingStandIn imaging(t.participant(), "calibration-rig", 9.6);
  auto progress = t.participant().MakeReader<msg::AutofocusProgress>(dds::topics::kAutofocusProgress,
                                                                    dds::qos::kCommand);
  AfClient client(t.participant(), dds::topics::kAutofocusRequest);
  ASSERT_TRUE(progress->WaitForMatch(1, 10s));
  uint64_t id = 0;
  ASSERT_TRUE(client.Call(Request("search"), 10s, &id).ok());  // 38 frames: long enough to cancel
  auto prog = CollectProgress(*progress, id, 60s, [](const auto& v) { return v.size() >= 5; });
  ASSERT_GE(prog.size(), 5u);
  // A second run while busy is refused.
  auto busy = client.Call(Request("brent"), 10s);
  ASSERT_FALSE(busy.ok());
  EXPECT_NE(busy.status().message().find("busy"), std::string::npos);
  msg::AutofocusRequest cancel;
  cancel.cancel(true);
  auto cancel_rep = client.Call(cancel, 10s);
  ASSERT_TRUE(cancel_rep.ok()) << cancel_rep.status().ToString();
  auto final_rep = client.WaitReply(id, 60s);
  ASSERT_TRUE(final_rep.ok()) << final_rep.status().ToString();
  EXPECT_EQ(final_rep->status().code(), msg::REPLY_CANCELLED);
  EXPECT_NE(final_rep->status().message().find("cancelled"), std::string::npos);
  auto rest = CollectProgress(*progress, id, 5s, [&](const auto& v) {
    return prog.size() + v.size() >= final_rep->images();
  });
  prog.insert(prog.end(), rest.begin(), rest.end());
  ASSERT_EQ(prog.size(), final_rep->images());
  const auto best = std::max_element(prog.begin(), prog.end(),
                                     [](const auto& a, const auto& b) { return a.g() < b.g(); });
  EXPECT_NEAR(imaging.wd_mm(), best->working_distance_mm(), 1e-9);
  EXPECT_NEAR(final_rep->working_distance_mm(), best->working_distance_mm(), 1e-9);
  EXPECT_EQ(svc.Stop(), 0) << svc.Log();
}

TEST(AutofocusService, BadRequestsAreRefusedWithAReason) {
  testing::ServiceTest t;
  auto& svc = t.Start("autofocus");
  ASSERT_TRUE(t.WaitHealthy("autofocus")) << svc.Log();
  AfClient client(t.participant(), dds::topics::kAutofocusRequest);
  auto bad_method = client.Call(Request("newton"), 10s);
  ASSERT_FALSE(bad_method.ok());
  EXPECT_EQ(bad_method.status().code(), StatusCode::kRefused);
  EXPECT_NE(bad_method.status().message().find("newton"), std::string::npos);
  msg::AutofocusRequest bad_range = Request("brent");
  bad_range.wd_min_mm(12.0);
  auto r = client.Call(bad_range, 10s);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("wd_min_mm"), std::string::npos);
  msg::AutofocusRequest cancel;
  cancel.cancel(true);
  auto c = client.Call(cancel, 10s);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("no autofocus run"), std::string::npos);
  EXPECT_EQ(svc.Stop(), 0) << svc.Log();
}

}  // namespace
}  // namespace semvs::autofocus
