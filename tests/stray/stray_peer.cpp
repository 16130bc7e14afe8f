// semvs_stray_peer: a second participant on the domain that is not the
// service it pretends to be (issue 19, "readers trust only their bound
// writer"). Until SIGTERM it publishes, as fast as a real service would:
//   - uniform grey frames on rt/semvs/imaging/frame, one per grab request it
//     sees (same request id: the frame a client waits for) and one per real
//     frame (the next sequence number, before imaging writes it);
//   - a servo output for every real frame (its sequence number, a 500 um/s
//     twist that would throw the stage off if it were obeyed);
//   - stage states at 100 Hz at a pose 400 um away, at rest, with a sequence
//     number ahead of the real stage's;
//   - Health samples: "autofocus" ACTIVE / OK (a service that is not running)
//     and "servo" ERROR (a service that is fine).
// It announces itself as "semvs-stray-peer". Every 200 ms it prints
// "stray: frames=N servo=N states=N health=N real_frames=N grabs=N".
#include <CLI/CLI.hpp>
#include <unistd.h>

#include <cstdio>

#include "semvs/dds/convert.h"
#include "semvs/dds/identity.h"
#include "semvs/dds/participant.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/signals.h"
#include "semvs/dds/topics.h"

using namespace std::chrono_literals;

namespace semvs {
namespace {

namespace topics = dds::topics;

struct Counts {
  uint64_t frames = 0, servo = 0, states = 0, health = 0, real_frames = 0, grabs = 0;
};

struct Stray {
  explicit Stray(dds::Participant& p)
      : self(p.guid_prefix()),
        frames(p, topics::kImagingFrame, dds::qos::kImageReliable),
        servo(p, topics::kServoOutput, dds::qos::kImageReliable),
        stage(p, topics::kStageState, dds::qos::kState),
        health(p, topics::kHealth, dds::qos::kHealth),
        real(p, topics::kImagingFrame, dds::qos::kImageReliable),
        grabs(p, dds::RequestTopic(topics::kImagingGrab), dds::qos::kCommand) {}

  void Grey(uint64_t request_id, uint64_t seq) {
    msg::Frame f;
    f.header().stamp(dds::NowTime());
    f.header().seq(seq);
    f.request_id(request_id);
    f.width(width);
    f.height(height);
    f.encoding("mono8");
    f.step(width);
    f.pixel_size_um(pixel_size_um);
    f.magnification(1000);
    f.working_distance_mm(10);
    f.dwell_time_us(1);
    f.stage_pose_known(false);
    f.pixels().assign(static_cast<size_t>(width) * height, 128);
    if (frames.Write(f)) ++n.frames;
  }
  void FakeServo(uint64_t seq) {
    msg::ServoOutput o;
    o.header().stamp(dds::NowTime());
    o.header().seq(seq);
    o.frame_seq(seq);
    o.twist(dds::ToMsgTwist((Twist6() << 500, -500, 500, 0.05, 0.05, 0.05).finished()));
    o.dof_mask(0x3f);
    o.status(msg::REPLY_OK);
    if (servo.Write(o)) ++n.servo;
  }
  void FakeState() {
    msg::StageState s;
    s.device_id(0);
    s.header().stamp(dds::NowTime());
    s.header().seq(++state_seq);
    s.pose(dds::ToMsg(Pose6{400, 400, 400, 0.1, 0.1, 0.1}));
    s.motion(msg::MOTION_SETTLED);
    if (stage.Write(s)) ++n.states;
  }
  void FakeHealth(const char* service, msg::HealthLevel level, const char* text) {
    msg::Health h;
    h.service(service);
    h.header().stamp(dds::NowTime());
    h.header().seq(++health_seq);
    h.lifecycle(msg::LIFECYCLE_ACTIVE);
    h.level(level);
    h.message(text);
    h.pid(static_cast<uint32_t>(::getpid()));
    h.host("stray");
    if (health.Write(h)) ++n.health;
  }
  // Answers every real frame and grab request seen since the last call.
  void Echo() {
    msg::Frame f;
    dds::SampleInfo info;
    while (real.TakeNext(&f, &info)) {
      if (!info.valid_data || dds::WriterPrefixOf(info.publication_handle) == self) continue;
      ++n.real_frames;
      width = f.width();
      height = f.height();
      pixel_size_um = f.pixel_size_um();
      last_seq = f.header().seq();
      FakeServo(last_seq);
      Grey(0, last_seq + 1);
    }
    msg::GrabRequest g;
    while (grabs.TakeNext(&g, &info)) {
      if (!info.valid_data) continue;
      ++n.grabs;
      Grey(g.id().request_id(), last_seq + 1);
    }
  }

  std::string self;
  dds::Writer<msg::Frame> frames;
  dds::Writer<msg::ServoOutput> servo;
  dds::Writer<msg::StageState> stage;
  dds::Writer<msg::Health> health;
  dds::Reader<msg::Frame> real;
  dds::Reader<msg::GrabRequest> grabs;
  uint32_t width = 64, height = 64;
  double pixel_size_um = 0.1;
  uint64_t last_seq = 0, state_seq = 1000000000, health_seq = 0;
  Counts n;
};

int Run() {
  dds::InstallTerminationHandlers();
  dds::ParticipantOptions po;
  po.name = "semvs-stray-peer";
  po.domain_id = dds::DefaultDomainId();  // $SEMVS_DOMAIN (the test's)
  dds::Participant p(po);
  Stray s(p);
  std::printf("stray: participant %s on domain %u\n", p.guid_prefix().c_str(), po.domain_id);
  std::fflush(stdout);
  auto next_print = dds::Clock::now();
  auto next_health = dds::Clock::now();
  while (!dds::TerminationRequested()) {
    s.Echo();
    s.FakeState();
    if (dds::Clock::now() >= next_health) {
      s.FakeHealth("autofocus", msg::HEALTH_OK, "");
      s.FakeHealth("servo", msg::HEALTH_ERROR, "stray: servo is broken");
      next_health += 200ms;
    }
    if (dds::Clock::now() >= next_print) {
      std::printf("stray: frames=%llu servo=%llu states=%llu health=%llu real_frames=%llu grabs=%llu\n",
                  static_cast<unsigned long long>(s.n.frames), static_cast<unsigned long long>(s.n.servo),
                  static_cast<unsigned long long>(s.n.states), static_cast<unsigned long long>(s.n.health),
                  static_cast<unsigned long long>(s.n.real_frames), static_cast<unsigned long long>(s.n.grabs));
      std::fflush(stdout);
      next_print += 200ms;
    }
    // Pace the 100 Hz state stream on the frame reader's own condition (it
    // wakes at once for a real frame, so the fakes race imaging's).
    s.real.raw()->wait_for_unread_message(eprosima::fastrtps::Duration_t(0, 10000000));
  }
  return 0;
}

}  // namespace
}  // namespace semvs

int main(int argc, char** argv) {
  CLI::App app{"a stray DDS participant publishing fake frames, servo outputs, stage states and health "
               "(issue 19 tests); runs until SIGTERM", "semvs_stray_peer"};
  CLI11_PARSE(app, argc, argv);
  try {
    return semvs::Run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "semvs_stray_peer: %s\n", e.what());
    return 1;
  }
}
