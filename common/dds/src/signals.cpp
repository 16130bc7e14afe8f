#include "semvs/dds/signals.h"

#include <atomic>
#include <csignal>

namespace semvs::dds {
namespace {
std::atomic<bool> g_terminate{false};
extern "C" void OnSignal(int) { g_terminate.store(true); }
}  // namespace

void InstallTerminationHandlers() {
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

bool TerminationRequested() { return g_terminate.load(); }
void RequestTermination() { g_terminate.store(true); }

}  // namespace semvs::dds
