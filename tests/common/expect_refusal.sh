#!/bin/sh
# expect_refusal.sh REGEX COMMAND [ARG...]: an end-to-end check that COMMAND refuses its input
# cleanly. Passes when COMMAND exits with a status from 1 to 125 (an error it reports; 128 + N is a
# death by signal N, e.g. 139 for SIGSEGV), writes exactly one line on stdout and stderr together,
# and that line matches the extended regular expression REGEX.
regex=$1
shift
out=$("$@" 2>&1)
status=$?
printf '%s\n' "$out"
if [ "$status" -lt 1 ] || [ "$status" -gt 125 ]; then
  echo "expect_refusal: exit status $status, expected an error status (1 to 125)"
  exit 1
fi
lines=$(printf '%s\n' "$out" | wc -l)
if [ -z "$out" ] || [ "$lines" -ne 1 ]; then
  echo "expect_refusal: $lines lines of output, expected one"
  exit 1
fi
if ! printf '%s\n' "$out" | grep -Eq -- "$regex"; then
  echo "expect_refusal: the line does not match: $regex"
  exit 1
fi
echo "expect_refusal: exit status $status, one line as expected"
