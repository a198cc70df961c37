#!/bin/bash
# Remote hits against folder hits of the showcase, for two kiln binaries (BEFORE and AFTER) against
# one bazel-remote (BAZEL_REMOTE), runs interleaved so that both see the same machine; N runs each.
# Run from the source tree: BEFORE=old/kiln AFTER=build/kiln BAZEL_REMOTE=/path/to/bazel-remote
# docs/bench/remote_ratio.sh
set -euo pipefail
BEFORE=$(realpath ${BEFORE:?the kiln to compare against}) AFTER=$(realpath ${AFTER:-build/kiln})
declare -A BIN=([before]=$BEFORE [after]=$AFTER)
S=$PWD/samples/showcase.toml
W=/tmp/benchr; rm -rf $W; mkdir -p $W; cd $W
${BAZEL_REMOTE:-bazel-remote} --dir $W/br --max_size 2 --http_address 127.0.0.1:18591 --grpc_address none > $W/br.log 2>&1 &
BR=$!
trap "kill $BR" EXIT
sleep 1.5
$AFTER bake $S -q -o seed --cache c --cache http://127.0.0.1:18591/team
N=${N:-11}
declare -A T
for i in $(seq 1 $N); do
  for k in before after; do
    rm -rf hit hl; t0=$(date +%s%N); ${BIN[$k]} bake $S -q -o hit --cache c > /dev/null; t1=$(date +%s%N)
    T[$k.folder]+=" $(( (t1 - t0) / 1000000 ))"
    rm -rf hit hl; t0=$(date +%s%N); ${BIN[$k]} bake $S -q -o hit --cache hl --cache http://127.0.0.1:18591/team > /dev/null; t1=$(date +%s%N)
    T[$k.remote]+=" $(( (t1 - t0) / 1000000 ))"
  done
done
for k in before after; do
  python3 -c "import statistics as s,sys; f=[int(x) for x in sys.argv[2].split()]; r=[int(x) for x in sys.argv[3].split()]; print(f'{sys.argv[1]}: folder hits median {s.median(f):.0f} ms (min {min(f)}), remote hits median {s.median(r):.0f} ms (min {min(r)}), ratio {s.median(r)/s.median(f):.2f} (n={len(f)})')" $k "${T[$k.folder]}" "${T[$k.remote]}"
done
rm -rf hit hl; $AFTER bake $S -q -o hit --cache hl --cache http://127.0.0.1:18591/team; diff -r seed hit -x .kiln_log && echo "remote hits (after) equal the bake byte for byte"
