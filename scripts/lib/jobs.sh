# Sourced by the training scripts: background jobs waited for one by one, so that a
# failed run stops the script (a bare `wait` returns 0 even when a job failed, and the
# next stage would start from missing or stale weights).
#
#   start_job CMD ARGS...   runs CMD in the background and records its pid
#   wait_jobs               waits for every recorded job; fails naming how many failed
started_jobs=()

start_job() {
  "$@" &
  started_jobs+=("$!")
}

wait_jobs() {
  local pid failed=0
  for pid in "${started_jobs[@]}"; do
    wait "$pid" || failed=$((failed + 1))
  done
  started_jobs=()
  if ((failed > 0)); then
    echo "${0##*/}: $failed background job(s) failed; see their logs" >&2
    return 1
  fi
}
