// `semvs autofocus`: runs an autofocus on the running services over DDS
// (domain $SEMVS_DOMAIN or --domain, loopback profile unless --profile).
//   semvs autofocus [--method closed-loop|search|brent|model] [--wd-min-mm A --wd-max-mm B]
//                   [--function NAME] [--roi x,y,w,h] [--json] [--timeout-s T]
//   semvs autofocus --cancel
// Prints the progress (images, WD, G, ε) and the final reply.
// Exit codes: 0 converged; 1 not converged or error; 2 bad input; 3 refused;
// 4 cancelled; 5 no autofocus service answered in time.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "Autofocus.h"
#include "AutofocusPubSubTypes.h"
#include "semvs/autofocus/autofocus.h"
#include "semvs/cli/command.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"

namespace semvs::autofocus {
namespace {

enum CliExit : int { kOk = 0, kNotOk = 1, kUsage = 2, kRefusedExit = 3, kCancelledExit = 4, kNoService = 5 };
using Ms = std::chrono::milliseconds;

const char* CodeName(msg::ReplyCode c) {
  switch (c) {
    case msg::REPLY_OK: return "ok";
    case msg::REPLY_ACCEPTED: return "accepted";
    case msg::REPLY_REFUSED: return "refused";
    case msg::REPLY_ERROR: return "error";
    case msg::REPLY_CANCELLED: return "cancelled";
    case msg::REPLY_TIMEOUT: return "timeout";
  }
  return "?";
}

struct CliArgs {
  uint32_t domain = dds::DefaultDomainId();
  std::string profile = "semvs_loopback", method, function, roi_text;
  double wd_min = 0, wd_max = 0, timeout_s = 300, connect_s = 5;
  bool json = false, cancel = false;
};

// Parses the command line; -1 to go on, else the exit code.
int ParseArgs(int argc, char** argv, CliArgs* a) {
  CLI::App app{"autofocus the column (talks to semvs-autofocus, which drives semvs-imaging)"};
  app.add_option("--method", a->method, "closed-loop | search | brent | model (default: the service's)")
      ->check(CLI::IsMember({"closed-loop", "search", "brent", "model"}));
  app.add_option("--wd-min-mm", a->wd_min, "lower working-distance limit (mm)");
  app.add_option("--wd-max-mm", a->wd_max, "upper working-distance limit (mm)");
  app.add_option("--function", a->function, "sharpness function (default: gradient G, eq. 6.3)");
  app.add_option("--roi", a->roi_text, "region of interest x,y,width,height (px)");
  app.add_flag("--json", a->json, "print the result as JSON");
  app.add_flag("--cancel", a->cancel, "cancel the autofocus run in progress");
  app.add_option("--timeout-s", a->timeout_s, "how long to wait for the result")->check(CLI::Range(0.1, 3600.0));
  app.add_option("--connect-timeout-s", a->connect_s, "how long to wait for the service")
      ->check(CLI::Range(0.1, 600.0));
  app.add_option("--domain", a->domain, "DDS domain id (default $SEMVS_DOMAIN or 0)");
  app.add_option("--profile", a->profile, "participant profile from deploy/qos/semvs_qos.xml");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  if ((a->wd_min != 0 || a->wd_max != 0) && !(a->wd_min > 0 && a->wd_max > a->wd_min)) {
    std::fprintf(stderr, "semvs autofocus: need 0 < --wd-min-mm < --wd-max-mm\n");
    return kUsage;
  }
  return -1;
}

// The request from the arguments; false (message printed) on a bad --roi.
bool BuildRequest(const CliArgs& a, msg::AutofocusRequest* req) {
  if (!a.roi_text.empty()) {
    std::istringstream is(a.roi_text);
    long v[4];
    char c1 = 0, c2 = 0, c3 = 0;
    if (!(is >> v[0] >> c1 >> v[1] >> c2 >> v[2] >> c3 >> v[3]) || c1 != ',' || c2 != ',' || c3 != ',' ||
        v[0] < 0 || v[1] < 0 || v[2] <= 0 || v[3] <= 0) {
      std::fprintf(stderr, "semvs autofocus: --roi must be x,y,width,height (non-negative, size > 0)\n");
      return false;
    }
    req->roi_x(v[0]); req->roi_y(v[1]); req->roi_width(v[2]); req->roi_height(v[3]);
  }
  req->method(a.method);
  req->function(a.function);
  req->wd_min_mm(a.wd_min);
  req->wd_max_mm(a.wd_max);
  req->cancel(a.cancel);
  return true;
}

// Waits for the reply to request `id` until the timeout, printing (or
// collecting into `jprog`) every progress sample of that request.
Result<msg::AutofocusReply> AwaitReply(const CliArgs& a, dds::Client<msg::AutofocusRequest, msg::AutofocusReply>& client,
                                       dds::Reader<msg::AutofocusProgress>& progress, uint64_t id,
                                       nlohmann::json* jprog) {
  const auto drain = [&] {
    msg::AutofocusProgress pr;
    dds::SampleInfo info;
    while (progress.TakeNext(&pr, &info)) {
      if (!info.valid_data || pr.request_id() != id) continue;
      jprog->push_back({{"images", pr.images()}, {"working_distance_mm", pr.working_distance_mm()},
                        {"g", pr.g()}, {"epsilon", pr.epsilon()}});
      if (!a.json)
        std::printf("  image %3u  WD %.6f mm  G %.4g  eps %.4g\n", pr.images(), pr.working_distance_mm(), pr.g(),
                    pr.epsilon());
    }
  };
  const auto deadline = dds::Clock::now() + Ms(static_cast<int64_t>(a.timeout_s * 1000));
  Result<msg::AutofocusReply> last = Status(StatusCode::kTimeout, "no result");
  while (dds::Clock::now() < deadline) {
    last = client.WaitReply(id, Ms(100));
    drain();
    if (last.ok() || last.status().code() != StatusCode::kTimeout) break;
  }
  drain();
  return last;
}

// Prints the final reply and returns the exit code.
int ReportReply(const CliArgs& a, const msg::AutofocusReply& r, const nlohmann::json& jprog) {
  const bool not_converged = r.status().message().rfind("not-converged", 0) == 0;
  if (a.json) {
    nlohmann::json j = {{"status", CodeName(r.status().code())}, {"message", r.status().message()},
                        {"converged", r.status().code() == msg::REPLY_OK && !not_converged},
                        {"working_distance_mm", r.working_distance_mm()}, {"images", r.images()},
                        {"time_s", r.time_s()}, {"confidence", r.confidence()}, {"progress", jprog}};
    std::cout << j.dump(2) << "\n";
  } else {
    std::printf("%s: %s\nWD %.6f mm after %u images in %.2f s, confidence %.2f\n", CodeName(r.status().code()),
                r.status().message().c_str(), r.working_distance_mm(), r.images(), r.time_s(), r.confidence());
  }
  if (r.status().code() == msg::REPLY_CANCELLED) return kCancelledExit;
  return r.status().code() == msg::REPLY_OK && !not_converged ? kOk : kNotOk;
}

int RunAutofocusCli(int argc, char** argv) {
  CliArgs a;
  if (const int rc = ParseArgs(argc, argv, &a); rc >= 0) return rc;
  msg::AutofocusRequest req;
  if (!BuildRequest(a, &req)) return kUsage;
  dds::ParticipantOptions po;
  po.domain_id = a.domain;
  po.profile = a.profile;
  po.name = "semvs-cli-autofocus";
  dds::Participant p(po);
  auto progress = p.MakeReader<msg::AutofocusProgress>(dds::topics::kAutofocusProgress, dds::qos::kCommand);
  dds::Client<msg::AutofocusRequest, msg::AutofocusReply> client(p, dds::topics::kAutofocusRequest);
  const Ms connect(static_cast<int64_t>(a.connect_s * 1000));
  if (!a.cancel) progress->WaitForMatch(1, connect);  // so the first progress samples are not missed
  uint64_t id = 0;
  const Result<msg::AutofocusReply> first = client.Call(req, connect, &id);
  if (!first.ok()) {
    std::fprintf(stderr, "semvs autofocus: %s\n", first.status().ToString().c_str());
    return first.status().code() == StatusCode::kRefused ? kRefusedExit : kNoService;
  }
  if (a.cancel) {
    std::printf("%s\n", first->status().message().c_str());
    return kOk;
  }
  if (!a.json) std::printf("%s (request %llu)\n", first->status().message().c_str(), static_cast<unsigned long long>(id));
  nlohmann::json jprog = nlohmann::json::array();
  const Result<msg::AutofocusReply> last = AwaitReply(a, client, *progress, id, &jprog);
  if (!last.ok()) {
    std::fprintf(stderr, "semvs autofocus: %s\n", last.status().ToString().c_str());
    return last.status().code() == StatusCode::kRefused ? kRefusedExit
           : last.status().code() == StatusCode::kTimeout ? kNoService : kNotOk;
  }
  return ReportReply(a, last.value(), jprog);
}

SEMVS_CLI_COMMAND("autofocus", "autofocus the column through semvs-autofocus (--method, --json, --cancel)",
                  RunAutofocusCli);

}  // namespace
}  // namespace semvs::autofocus
