#!/bin/sh
# expect_success.sh REGEX COMMAND [ARG...]: an end-to-end check that COMMAND succeeds and says
# what it should. Passes when COMMAND exits with status 0 and a line of its output (stdout and
# stderr together) matches the extended regular expression REGEX. (ctest's
# PASS_REGULAR_EXPRESSION alone ignores the exit status: a command that prints the line and then
# fails, or crashes, would pass.) Refusals: expect_refusal.sh.
regex=$1
shift
out=$("$@" 2>&1)
status=$?
printf '%s\n' "$out"
if [ "$status" -ne 0 ]; then
  echo "expect_success: exit status $status, expected 0"
  exit 1
fi
if ! printf '%s\n' "$out" | grep -Eq -- "$regex"; then
  echo "expect_success: no line matches: $regex"
  exit 1
fi
echo "expect_success: exit status 0 and a line matching the pattern"
