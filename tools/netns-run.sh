#!/usr/bin/env bash
# Runs a test command inside a private network namespace with only loopback
# up (ctest launcher of the bridge tests: Aravis discovery broadcasts on every
# interface, so these tests must never run on the host's network).
#  - gtest listing (--gtest_list_tests, test discovery): runs it as is;
#  - otherwise `unshare -n` (one namespace per test, so parallel tests never
#    see each other's fake cameras); where that is not allowed, as is when
#    already in a loopback-only namespace, else exits 77 (ctest SKIP_RETURN_CODE).
set -u
for a in "$@"; do
  if [ "$a" = "--gtest_list_tests" ]; then exec "$@"; fi
done
only_loopback() {
  local links
  links=$(ip -o link show 2>/dev/null | awk -F': ' '{print $2}' | sed 's/@.*//' | sort -u | tr '\n' ' ')
  [ "$links" = "lo " ]
}
# Always a namespace of its own when the machine allows it, even inside the
# test command's private namespace: tests run in parallel, and two fake
# cameras on one loopback would answer each other's discovery (GVCP port 3956).
if unshare -n true 2>/dev/null; then
  exec unshare -n -- bash -c 'ip link set lo up && exec "$@"' bash "$@"
fi
if only_loopback; then
  ip link set lo up 2>/dev/null
  exec "$@"
fi
echo "SKIP: cannot create a private network namespace here (unshare -n needs root or user namespaces);" \
     "the bridge tests talk to a fake GigE Vision camera and must not run on the host's network" >&2
exit 77
