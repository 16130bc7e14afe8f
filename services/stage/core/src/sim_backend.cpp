#include <cmath>
#include <iterator>

#include "semvs/stage/backend.h"

namespace semvs::stage {

namespace {
StageOptions Checked(const StageOptions& options) {
  std::string why;
  SEMVS_THROW_UNLESS(options.IsValid(&why), "stage options: " << why);
  return options;
}
}  // namespace

SimStage::SimStage(const StageOptions& options, double now_s)
    : options_(Checked(options)), state_(InitialState(options_, now_s)), rng_(options_.seed) {}

void SimStage::Take(std::vector<CommandEvent>&& events) {
  pending_events_.insert(pending_events_.end(), std::make_move_iterator(events.begin()),
                         std::make_move_iterator(events.end()));
}

void SimStage::AdvanceTo(double now_s) {
  const double sim_now = now_s + clock_offset_s_;
  // A clock that steps back (or a kFast jump ahead of the wall) never runs time backwards.
  if (!(sim_now > state_.time_s)) return;
  Advanced a = Advance(state_, sim_now - state_.time_s, options_);
  state_ = std::move(a.state);
  Take(std::move(a.events));
}

// kFast: a motion with a known end (move, brake, settle) completes at once;
// the skipped time is added to the offset so later wall-clock steps stay steps.
void SimStage::SkipIfFast() {
  if (options_.time_mode != TimeMode::kFast) return;
  const std::optional<double> rest = TimeToRest(state_, options_);
  if (!rest || *rest <= 0) return;
  Advanced a = Advance(state_, *rest, options_);
  state_ = std::move(a.state);
  Take(std::move(a.events));
  clock_offset_s_ += *rest;
}

Coords SimStage::DrawLandingError() {
  std::normal_distribution<double> unit(0.0, 1.0);
  Coords e;
  for (int i = 0; i < kNumAxes; ++i) e[i] = options_.Repeatability(i) * unit(rng_);
  return e;
}

Status SimStage::Execute(const Command& cmd, double now_s) {
  AdvanceTo(now_s);
  const bool is_move = cmd.kind == CommandKind::kMoveAbsolute || cmd.kind == CommandKind::kMoveRelative;
  // Draw only for accepted moves so that a refused command does not shift the sequence.
  Status status = Validate(cmd, state_, options_);
  if (!status.ok()) return status;
  Transition t = Apply(cmd, state_, options_, is_move ? DrawLandingError() : Coords::Zero());
  state_ = std::move(t.state);
  Take(std::move(t.events));
  return t.status;
}

void SimStage::Stop(const std::string& reason, double now_s) {
  AdvanceTo(now_s);
  Transition t = StopMotion(state_, options_, reason);
  state_ = std::move(t.state);
  Take(std::move(t.events));
}

void SimStage::InjectFaultForTest(const std::string& reason, double now_s) {
  AdvanceTo(now_s);
  Transition t = InjectFault(state_, options_, reason);
  state_ = std::move(t.state);
  Take(std::move(t.events));
}

StageReport SimStage::Poll(double now_s) {
  AdvanceTo(now_s);
  SkipIfFast();
  StageReport report;
  report.status = StatusOf(state_, options_);
  report.events = std::move(pending_events_);
  pending_events_.clear();
  return report;
}

}  // namespace semvs::stage
