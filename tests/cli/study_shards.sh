#!/usr/bin/env bash
# A Monte Carlo study run as 4 shards in background jobs (proxguard simulate --monte-carlo N
# --shard I/K) and merged (proxguard study merge) gives byte for byte the output of the same
# study run at once; merge rejects a missing shard, a shard given twice and a shard of another
# study, naming it.
set -euo pipefail
tool=$1
src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
args=(--monte-carlo 6 --seed 11 --config "$src/config/proxguard.yaml"
      --scenario "$src/config/scenarios/paper-demo.yaml" --fast --baselines full,full+ssm)
"$tool" simulate "${args[@]}" --json > "$tmp/single.json"
pids=()
for i in 0 1 2 3; do
  "$tool" simulate "${args[@]}" --shard "$i/4" > "$tmp/shard$i.jsonl" &
  pids+=($!)
done
for p in "${pids[@]}"; do wait "$p"; done
# Trials 0..5 over 4 shards: 2, 2, 1, 1 trial lines after each header.
for i in 0 1 2 3; do
  want=$((i < 2 ? 3 : 2))
  got=$(wc -l < "$tmp/shard$i.jsonl")
  [ "$got" -eq "$want" ] || { echo "shard $i: $got lines, expected $want"; exit 1; }
done
"$tool" study merge "$tmp/shard3.jsonl" "$tmp/shard1.jsonl" "$tmp/shard0.jsonl" "$tmp/shard2.jsonl" --json \
  > "$tmp/merged.json"
cmp "$tmp/single.json" "$tmp/merged.json" || { echo "merged study differs from the single run"; exit 1; }
# The text summary too.
"$tool" simulate "${args[@]}" > "$tmp/single.txt"
"$tool" study merge "$tmp"/shard*.jsonl > "$tmp/merged.txt"
cmp "$tmp/single.txt" "$tmp/merged.txt" || { echo "merged summary differs"; exit 1; }
expect_fail() {  # expect_fail TEXT ARGS...: exit 1 with TEXT on stderr
  local text=$1
  shift
  if "$tool" study merge "$@" 2> "$tmp/err"; then echo "accepted: $*"; exit 1; fi
  grep -q -- "$text" "$tmp/err" || { echo "no '$text' in: $(cat "$tmp/err")"; exit 1; }
}
expect_fail "3 shards given, the study has 4" "$tmp/shard0.jsonl" "$tmp/shard1.jsonl" "$tmp/shard2.jsonl"
expect_fail "shard 1/4 given twice" "$tmp/shard0.jsonl" "$tmp/shard1.jsonl" "$tmp/shard1.jsonl" "$tmp/shard3.jsonl"
"$tool" simulate --monte-carlo 6 --seed 12 --config "$src/config/proxguard.yaml" \
  --scenario "$src/config/scenarios/paper-demo.yaml" --fast --baselines full,full+ssm --shard 2/4 > "$tmp/other.jsonl"
expect_fail "shard 2/4 is of another study" "$tmp/shard0.jsonl" "$tmp/shard1.jsonl" "$tmp/other.jsonl" "$tmp/shard3.jsonl"
# the same trials with other baselines are another study too
"$tool" simulate --monte-carlo 6 --seed 11 --config "$src/config/proxguard.yaml" \
  --scenario "$src/config/scenarios/paper-demo.yaml" --fast --baselines full --shard 3/4 > "$tmp/fewer.jsonl"
expect_fail "shard 3/4 is of another study" "$tmp/shard0.jsonl" "$tmp/shard1.jsonl" "$tmp/shard2.jsonl" "$tmp/fewer.jsonl"
printf 'not json\n' > "$tmp/bad.jsonl"
expect_fail "bad.jsonl:1: not a JSON object" "$tmp/bad.jsonl"
echo "4 shards merged into the single run's study; bad merges rejected"
