#pragma once
// Process-wide SIGINT/SIGTERM latch: handlers only set a flag; loops poll
// TerminationRequested() (the Dispatcher checks it at least every 100 ms).
namespace semvs::dds {
void InstallTerminationHandlers();
bool TerminationRequested();
void RequestTermination();  // same effect, from code (tests, fatal errors)
}  // namespace semvs::dds
