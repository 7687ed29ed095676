#!/bin/bash
# Wall time of the same 8-trial sweep: one local Ray node (2 CPUs) vs two Ray nodes on this machine (1 CPU each).
# The figures of docs/sweeps.md ("Measured: one node vs two nodes"):
#     bash benchmarks/bench_sweep.sh 1; bash benchmarks/bench_sweep.sh 2; cat "$OUT/times.txt"
# (OUT, default a fresh scratch folder per call, holds the logs and times.txt; PY defaults to the repo's venv).
set -u
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PY=${PY:-$ROOT/.venv/bin/python}
OUT=${OUT:-$(mktemp -d /tmp/ladlecrane-bench-sweep.XXXX)}
echo "output in $OUT"
export RAY_USAGE_STATS_ENABLED=0
ARGS="--algo ppo --timesteps 4096 --n-envs 2 -p n_steps=128 batch_size=128 n_epochs=2 --env-kwargs episode_time_limit=10 --eval-freq 0 --checkpoint-freq 2048 --grid seed=0,1,2,3,4,5,6,7 --cpus-per-trial 1"
cd "$OUT"
rep=${1:-1}
uptime > load_$rep.txt
# one node
T=$(mktemp -d /tmp/mA.XXXX)
s=$(date +%s.%N)
setsid $PY -m agents.sweep $ARGS --num-cpus 2 --ray-temp-dir $T --storage "$OUT/out" --name one_$rep > one_$rep.log 2>&1
e=$(date +%s.%N); echo "one_node rc=$? wall=$(echo "$e - $s" | bc)" >> times.txt
uptime >> load_$rep.txt
rm -rf $T
# two nodes
T=$(mktemp -d /tmp/mB.XXXX)
P=$($PY -c "import socket; s=socket.socket(); s.bind(('127.0.0.1',0)); print(s.getsockname()[1])")
C=$($PY -c "import socket; s=socket.socket(); s.bind(('127.0.0.1',0)); print(s.getsockname()[1])")
D=$($PY -c "import socket; s=socket.socket(); s.bind(('127.0.0.1',0)); print(s.getsockname()[1])")
s0=$(date +%s.%N)
setsid $PY -m ray.scripts.scripts start --block --head --port $P --num-cpus 1 --node-ip-address 127.0.0.1 --temp-dir $T --include-dashboard=false --dashboard-port $D --ray-client-server-port $C --disable-usage-stats > head_$rep.log 2>&1 &
HEAD=$!
until grep -q "Ray runtime started" head_$rep.log; do sleep 0.2; done
setsid $PY -m ray.scripts.scripts start --block --address 127.0.0.1:$P --num-cpus 1 --node-ip-address 127.0.0.1 --temp-dir $T --disable-usage-stats > worker_$rep.log 2>&1 &
WORKER=$!
until grep -q "Ray runtime started" worker_$rep.log; do sleep 0.2; done
s=$(date +%s.%N)
echo "cluster_start=$(echo "$s - $s0" | bc)" >> times.txt
$PY -m agents.sweep $ARGS --address 127.0.0.1:$P --storage "$OUT/out" --name two_$rep > two_$rep.log 2>&1
e=$(date +%s.%N); echo "two_nodes rc=$? wall=$(echo "$e - $s" | bc)" >> times.txt
uptime >> load_$rep.txt
kill -TERM $WORKER; sleep 2; kill -TERM $HEAD; sleep 3
kill -KILL -$WORKER -$HEAD 2>/dev/null
rm -rf $T
