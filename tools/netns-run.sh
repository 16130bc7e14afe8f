#!/usr/bin/env bash
# Runs a test command inside a private network namespace with only loopback
# up (ctest launcher of the bridge tests: Aravis discovery broadcasts on every
# interface, so these tests must never run on the host's network).
#  - already in a namespace with nothing but loopback: runs the command as is;
#  - gtest listing (--gtest_list_tests, test discovery): runs it as is;
#  - otherwise `unshare -n`; when the machine does not allow that, exits 77
#    (ctest SKIP_RETURN_CODE) saying why.
set -u
for a in "$@"; do
  if [ "$a" = "--gtest_list_tests" ]; then exec "$@"; fi
done
only_loopback() {
  local links
  links=$(ip -o link show 2>/dev/null | awk -F': ' '{print $2}' | sed 's/@.*//' | sort -u | tr '\n' ' ')
  [ "$links" = "lo " ]
}
if only_loopback; then
  ip link set lo up 2>/dev/null
  exec "$@"
fi
if ! unshare -n true 2>/dev/null; then
  echo "SKIP: cannot create a private network namespace here (unshare -n needs root or user namespaces);" \
       "the bridge tests talk to a fake GigE Vision camera and must not run on the host's network" >&2
  exit 77
fi
exec unshare -n -- bash -c 'ip link set lo up && exec "$@"' bash "$@"
