# Sourced by the scripts that start a daemon of their own on loopback (demo, daemon-eval):
# the operator's POTAMOI_* settings are meant for the operator's daemons. A token or TLS
# would refuse these scripts' plain requests, and a log level above info would hide the
# lines they read the port and readiness from.
#
#   "${without_potamoi_env[@]}" CMD ARGS... &
#
# runs CMD with every POTAMOI_* variable unset; env execs CMD, so $! is CMD's pid. (An
# array, not a function: a function run with & is a subshell, whose pid $! would be, and
# a TERM sent there would leave the daemon running.)
without_potamoi_env=(env)
while read -r potamoi_var; do
  without_potamoi_env+=(-u "$potamoi_var")
done < <(compgen -e | grep '^POTAMOI_' || true)
