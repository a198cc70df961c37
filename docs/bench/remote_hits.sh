#!/bin/bash
# Remote hits (bazel-remote 2.6.x built from its Go source, default zstd storage, on 127.0.0.1) into
# an empty first level, beside folder hits and a no-op re-bake, of the showcase; each hit run into
# a fresh output folder, 15 runs each. Run from the source tree: BAZEL_REMOTE=/path/to/bazel-remote
# docs/bench/remote_hits.sh
set -euo pipefail
K=$(realpath ${KILN:-build/kiln})
S=${SHOWCASE:-$PWD/samples/showcase.toml}
W=/tmp/benchc; rm -rf $W; mkdir -p $W; cd $W
${BAZEL_REMOTE:-bazel-remote} --dir $W/br --max_size 2 --http_address 127.0.0.1:18590 --grpc_address none > $W/br.log 2>&1 &
BR=$!
trap "kill $BR" EXIT
sleep 1.5
$K bake $S -q -o seed --cache c --cache http://127.0.0.1:18590/team   # fills both levels
run() {  # label, then the command; 15 runs
  local label=$1; shift
  local all=()
  for i in $(seq 1 15); do
    rm -rf hit hl
    local t0=$(date +%s%N); "$@" > /dev/null; local t1=$(date +%s%N)
    all+=($(( (t1 - t0) / 1000000 )))
  done
  python3 -c "import statistics as s,sys; v=[int(x) for x in sys.argv[2:]]; print(f'{sys.argv[1]}: mean {s.mean(v):.0f} ms, sd {s.stdev(v):.0f}, min {min(v)}, median {s.median(v):.0f} (n={len(v)})')" "$label" "${all[@]}"
}
run "no-op rebake" $K bake $S -q -o seed
run "folder hits" $K bake $S -q -o hit --cache c
run "remote hits, empty first level" $K bake $S -q -o hit --cache hl --cache http://127.0.0.1:18590/team
rm -rf hit hl; $K bake $S -q -o hit --cache hl --cache http://127.0.0.1:18590/team; diff -r seed hit -x .kiln_log && echo "remote hits equal the bake byte for byte"
