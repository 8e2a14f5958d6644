# shellcheck shell=bash
# Sourced by the scripts that score a model on the held-out evaluation sets (stage-checks,
# held-out-checks, train-default): the one recipe of each set, made under DATA/eval when
# missing. Scenes come from per-sample seeds, so any thread count gives the same set.
#
#   eval_set NAME   # prints DATA/eval/NAME, generating it first with SYNTH (potamoi-synth)
#                   # if missing; DATA and SYNTH are the caller's
#
# val-b: 2,500 samples from seed 4244, all in the train split (where the serving score
# threshold is chosen); held-e: 3,000 from seed 99; held-a: 1,200 from seed 424242; held-d:
# held-a's scenes at 1920 x 1080. Scored on their train splits.
eval_set() {
  local name=$1 dir=$DATA/eval/$1 args
  case $name in
    val-b) args=(--num 2500 --seed 4244 --width 640 --height 360 --train-only) ;;
    held-e) args=(--num 3000 --seed 99 --width 640 --height 360) ;;
    held-a) args=(--num 1200 --seed 424242 --width 640 --height 360) ;;
    held-d) args=(--num 1200 --seed 424242 --width 1920 --height 1080) ;;
    *) echo "eval_set: no recipe for '$name'" >&2; return 2 ;;
  esac
  if [[ ! -d $dir ]]; then
    mkdir -p "$DATA/eval"
    # Written beside and renamed when complete: a run killed midway (even by SIGKILL) leaves
    # no half set that the check above would take for a whole one next time.
    rm -rf "$dir.partial"
    "$SYNTH" generate --out "$dir.partial" "${args[@]}" --threads "$(nproc)" >/dev/null ||
      { rm -rf "$dir.partial"; return 1; }
    mv "$dir.partial" "$dir"
  fi
  echo "$dir"
}
