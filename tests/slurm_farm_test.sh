#!/bin/sh
# Farm.SlurmChunksJoinIntoTheOneProcessVideo: scripts/farm-slurm.sh on a real
# Slurm cluster of one node that this test starts on localhost and stops
# again (Debian's slurm-wlm and munge, from scripts/install-deps.sh): its own
# munged on a private socket with a private key, slurmctld and slurmd on free
# private ports with a private slurm.conf; nothing of a system Slurm or MUNGE
# is used or touched.
#
#  1. A generated speech (a chirp, $POSETALK_FARM_TEST_SECONDS long, the
#     issue's 10 minutes by default) in 4 chunks, lossless (--crf 0): the
#     joined MP4 against one `posetalk synth` of the same speech and options:
#     the same frame count, video and sound durations, frame timestamps, the
#     decoded sound identical (md5 of the PCM) and every decoded frame
#     identical (framemd5).
#  2. A 20 s speech (MP3) in 3 chunks at synth's default --crf 18: the same frame
#     count and durations; every frame within the encoder's noise of the one
#     run's (PSNR, ffmpeg's psnr filter): each at least 40 dB from the one
#     run's, and no frame further from the lossless frames than the one run's
#     worst frame is (1 dB slack); the sound identical.
#  3. A batch CSV of 3 rows (one broken) in 2 sub-batches: --wait fails, the
#     merged report is the one-process `synth --batch` report (line numbers,
#     outputs, statuses, frames), the good videos are the one process's, and
#     the sub-batch CSVs are gone.
#  4. Chunks that all fail: --wait returns (Slurm cancels the final job) with
#     exit 1 and names the failed tasks.
# At the end every job is cancelled and every daemon stopped, and no
# slurmctld, slurmd, slurmstepd or munged that was not running before is left.
#
# Usage: slurm_farm_test.sh POSETALK_BINARY SOURCE_DIR
# The whole test takes about 4 minutes on 2 cores with the default 10-minute
# speech (POSETALK_FARM_TEST_SECONDS=60 makes it a minute, for a quick look).
set -u
posetalk=$1
src=$2
seconds=${POSETALK_FARM_TEST_SECONDS:-600}
farm="sh $src/scripts/farm-slurm.sh"
small="-D camera.width=64 -D camera.height=64 -D samples=1 --preset ultrafast"
start_time=$(date +%s)

say() { echo "slurm farm test: $*" >&2; }
fail() { say "FAIL: $*"; exit 1; }

for tool in slurmctld slurmd sbatch squeue sinfo scontrol scancel munged munge ffmpeg ffprobe; do
  command -v "$tool" >/dev/null 2>&1 ||
    fail "$tool is missing: run scripts/install-deps.sh (it installs Debian's slurm-wlm, munge and ffmpeg)"
done
[ -x "$posetalk" ] || fail "no posetalk binary at $posetalk"

# Daemons already running (a system Slurm or MUNGE): left alone, and not
# counted as ours at the end.
daemons="slurmctld slurmd slurmstepd munged"
before=""
for d in $daemons; do before="$before $(pgrep -x "$d" | tr '\n' ' ')"; done

scratch=$(mktemp -d "${TMPDIR:-/tmp}/posetalk-slurm-test.XXXXXX") || fail "no scratch folder"
scratch=$(cd "$scratch" && pwd -P)
# munged wants its socket's folders searchable by all, its key's not writable by others.
chmod 711 "$scratch"
mkdir -m 755 "$scratch/munge"
mkdir -m 700 "$scratch/key" "$scratch/state" "$scratch/spool" "$scratch/log"
mkdir "$scratch/work"

munged_pid="" ctld_pid="" slurmd_pid="" watchdog_pid=""
export SLURM_CONF="$scratch/slurm.conf"

# Waits up to $2 seconds for process $1 to end.
wait_gone() {
  n=0
  while kill -0 "$1" 2>/dev/null; do
    [ "$n" -lt $(($2 * 5)) ] || return 1
    sleep 0.2
    n=$((n + 1))
  done
}
stop() {  # PID NAME: TERM, then KILL after 15 s
  [ -n "$1" ] || return 0
  kill "$1" 2>/dev/null || return 0
  wait_gone "$1" 15 || { say "$2 ($1) did not stop on TERM: killing it"; kill -9 "$1" 2>/dev/null; wait_gone "$1" 5; }
}
teardown() {
  rc=$?
  trap - EXIT INT TERM HUP
  [ -z "$watchdog_pid" ] || kill "$watchdog_pid" 2>/dev/null
  if [ -n "$ctld_pid" ] && kill -0 "$ctld_pid" 2>/dev/null; then
    jobs=$(squeue -h -o %A 2>/dev/null | tr '\n' ' ')
    if [ -n "$jobs" ]; then
      # shellcheck disable=SC2086
      scancel $jobs 2>/dev/null
      n=0
      while [ -n "$(squeue -h -o %A 2>/dev/null)" ] && [ "$n" -lt 100 ]; do sleep 0.3; n=$((n + 1)); done
    fi
  fi
  stop "$slurmd_pid" slurmd
  stop "$ctld_pid" slurmctld
  stop "$munged_pid" munged
  # Anything of ours still alive (a job's posetalk, a step daemon): named by
  # the scratch folder in its command line, or a daemon that is new.
  # (An exited process that its new parent has not reaped yet is not running.)
  left=""
  for p in $(pgrep -f "$scratch") $(for d in $daemons; do pgrep -x "$d"; done); do
    case " $before $left " in *" $p "*) continue ;; esac
    case $(ps -o stat= -p "$p" 2>/dev/null) in ''|Z*) continue ;; esac
    left="$left $p"
  done
  if [ -n "$left" ]; then
    # shellcheck disable=SC2086
    say "FAIL: still running after the test (killed now): $(ps -o pid=,args= -p "$(echo $left | tr ' ' ',')" 2>/dev/null | tr '\n' ';')"
    # shellcheck disable=SC2086
    kill -9 $left 2>/dev/null
    rc=1
  fi
  if [ "$rc" -ne 0 ]; then
    for f in "$scratch"/log/slurmctld.log "$scratch"/log/slurmd.log "$scratch"/munge/munged.log; do
      [ -f "$f" ] && { say "--- last lines of $f"; tail -n 15 "$f" >&2; }
    done
    for f in "$scratch"/work/*/logs/*.out; do
      [ -f "$f" ] && { say "--- $f"; tail -n 5 "$f" >&2; }
    done
  fi
  rm -rf "$scratch"
  if [ "$rc" -eq 0 ]; then
    say "ok after $(( $(date +%s) - start_time )) s; every job ended, every daemon stopped"
  else
    say "failed after $(( $(date +%s) - start_time )) s"
  fi
  exit "$rc"
}
trap teardown EXIT
trap 'exit 1' INT TERM HUP

# Two free TCP ports next to each other (none of this machine's sockets use them).
port_used() {
  hex=$(printf ':%04X' "$1")
  cat /proc/net/tcp /proc/net/tcp6 2>/dev/null | awk -v h="$hex" 'substr($2, length($2) - 4) == h || substr($3, length($3) - 4) == h { f = 1 } END { exit !f }'
}
port=""
for _ in 1 2 3 4 5 6 7 8 9 10; do
  p=$((20000 + $(od -An -N2 -tu2 /dev/urandom | tr -d ' ') % 30000))
  if ! port_used "$p" && ! port_used $((p + 1)); then port=$p; break; fi
done
[ -n "$port" ] || fail "no two free TCP ports found"

# MUNGE: a private key and socket.
dd if=/dev/urandom of="$scratch/key/munge.key" bs=1024 count=1 2>/dev/null
chmod 600 "$scratch/key/munge.key"
sock=$scratch/munge/munge.socket
# In the foreground (-F) as a child of this test, so that it ends with it.
munged -F --socket="$sock" --key-file="$scratch/key/munge.key" --pid-file="$scratch/munge/munged.pid" \
  --log-file="$scratch/munge/munged.log" --seed-file="$scratch/munge/munged.seed" 2>"$scratch/log/munged.out" &
munged_pid=$!
n=0
until munge -S "$sock" -n 2>/dev/null | unmunge -S "$sock" >/dev/null 2>&1; do
  kill -0 "$munged_pid" 2>/dev/null || fail "munged exited: $(cat "$scratch/log/munged.out")"
  [ "$n" -lt 50 ] || fail "the private munged does not answer on $sock"
  sleep 0.2
  n=$((n + 1))
done

# Slurm: a node of this machine's CPUs and 90% of its memory, one partition.
host=$(hostname -s)
cpus=$(nproc)
mem=$(awk '/^MemTotal:/ { print int($2 / 1024 * 0.9) }' /proc/meminfo)
cat >"$SLURM_CONF" <<EOF
# Written by tests/slurm_farm_test.sh: a private one-node cluster.
ClusterName=posetalktest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
StateSaveLocation=$scratch/state
SlurmdSpoolDir=$scratch/spool
SlurmctldPidFile=$scratch/slurmctld.pid
SlurmdPidFile=$scratch/slurmd.pid
SlurmctldLogFile=$scratch/log/slurmctld.log
SlurmdLogFile=$scratch/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SlurmdParameters=config_overrides
ReturnToService=2
MinJobAge=600
SchedulerParameters=sched_interval=2
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=farm Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D -f "$SLURM_CONF" >"$scratch/log/slurmctld.out" 2>&1 &
ctld_pid=$!
slurmd -D -f "$SLURM_CONF" >"$scratch/log/slurmd.out" 2>&1 &
slurmd_pid=$!
n=0
until [ "$(sinfo -h -n "$host" -o %t 2>/dev/null)" = idle ]; do
  kill -0 "$ctld_pid" 2>/dev/null || fail "slurmctld exited: $(tail -n 5 "$scratch/log/slurmctld.out")"
  kill -0 "$slurmd_pid" 2>/dev/null || fail "slurmd exited: $(tail -n 5 "$scratch/log/slurmd.out")"
  [ "$n" -lt 150 ] || fail "the node is not idle after 30 s: $(sinfo -N 2>&1)"
  sleep 0.2
  n=$((n + 1))
done
say "cluster up: slurmctld on port $port, node $host ($cpus CPUs, $mem MB), after $(( $(date +%s) - start_time )) s"

# Before ctest's TIMEOUT kills the test (and with it only its own children:
# Slurm's step daemons are not), stop the command running now, so that the
# EXIT trap cancels the jobs and stops the daemons.
limit=${POSETALK_FARM_TEST_LIMIT:-1500}
test_pid=$$
(
  self=$(exec sh -c 'echo "$PPID"')
  end=$(( $(date +%s) + limit ))
  while [ "$(date +%s)" -lt "$end" ]; do sleep 1; done
  echo "slurm farm test: FAIL: still running after $limit s: stopping" >&2
  kill -TERM "$test_pid"
  for p in $(pgrep -P "$test_pid"); do
    case " $self $munged_pid $ctld_pid $slurmd_pid " in *" $p "*) ;; *) kill -TERM "$p" 2>/dev/null ;; esac
  done
) &
watchdog_pid=$!

w=$scratch/work
frames_of() { ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=nb_read_frames -of csv=p=0 "$1"; }
duration_of() { ffprobe -v error -select_streams "$2:0" -show_entries stream=duration -of csv=p=0 "$1"; }
video_md5() { ffmpeg -v error -i "$1" -map 0:v:0 -f framemd5 - | grep -v '^#' | md5sum | cut -d' ' -f1; }
sound_md5() { ffmpeg -v error -i "$1" -map 0:a:0 -c:a pcm_f32le -f f32le - | md5sum | cut -d' ' -f1; }
# The worst frame's PSNR (dB) of $1 against $2 (identical frames count as 99).
worst_psnr() {
  ffmpeg -v error -i "$1" -i "$2" -lavfi "[0:v][1:v]psnr=stats_file=$w/psnr.log" -f null - || return 1
  awk '{ for (i = 1; i <= NF; i++) if ($i ~ /^psnr_avg:/) { v = substr($i, 10); if (v == "inf") v = 99;
         if (min == "" || v + 0 < min + 0) min = v } } END { print min }' "$w/psnr.log"
}
same_length() {  # JOINED ONE: frame count, video and sound durations
  fj=$(frames_of "$1") fo=$(frames_of "$2")
  { [ -n "$fo" ] && [ "$fj" = "$fo" ]; } || fail "$1 has $fj frames, the one-process video $fo"
  for s in v a; do
    dj=$(duration_of "$1" $s) d1=$(duration_of "$2" $s)
    awk -v a="$dj" -v b="$d1" 'BEGIN { exit !(a != "" && (a - b) ^ 2 < (1 / 30) ^ 2) }' ||
      fail "$1's $s stream lasts $dj s, the one-process video's $d1 s"
  done
}

# 1. The long speech, lossless, in 4 chunks.
t0=$(date +%s)
ffmpeg -v error -f lavfi -i "aevalsrc=0.5*sin(2*PI*(200+150*t/$seconds)*t):s=16000:d=$seconds" "$w/long.wav" ||
  fail "ffmpeg could not make the speech"
# shellcheck disable=SC2086
out=$($farm --audio "$w/long.wav" -o "$w/farm-long.mp4" --tasks 4 --partition farm --posetalk "$posetalk" \
        --workdir "$w/long" --wait --poll 1 -- --crf 0 $small) || fail "farm-slurm.sh --wait failed (long speech)"
{ echo "$out" | grep -q '^ARRAY_JOB=[0-9][0-9]*$' && echo "$out" | grep -q '^FINAL_JOB=[0-9][0-9]*$'; } ||
  fail "farm-slurm.sh printed no job ids: $out"
t1=$(date +%s)
for k in 1 2 3 4; do
  grep -q "^chunk $k: frames [0-9]*-[0-9]* on " "$w/long/logs/task-$k.out" || fail "task $k's log names no chunk"
done
# shellcheck disable=SC2086
"$posetalk" -q synth --audio "$w/long.wav" -o "$w/one-long.mp4" --crf 0 $small || fail "the one-process synth failed"
t2=$(date +%s)
same_length "$w/farm-long.mp4" "$w/one-long.mp4"
# Frame by frame: timestamps, durations, sizes and decoded pictures equal.
# Every process builds the head's BVH from the same rest shape before its
# first frame (src/pipeline/head_video.cpp); before it did, a chunk's BVH came
# from its own first frame, and 1 frame in 18,000 had a ray between two
# triangles take the other one (46.7 dB from the one run's).
frame_lines() { ffmpeg -v error -i "$1" -map 0:v:0 -f framemd5 - | grep -v '^#'; }
frame_lines "$w/farm-long.mp4" >"$w/farm.framemd5"
frame_lines "$w/one-long.mp4" >"$w/one.framemd5"
frames=$(wc -l <"$w/one.framemd5")
cut -d, -f1-5 "$w/farm.framemd5" >"$w/farm.times"
cut -d, -f1-5 "$w/one.framemd5" >"$w/one.times"
cmp -s "$w/farm.times" "$w/one.times" ||
  fail "the lossless chunks' frame timestamps, durations or sizes differ from the one-process video's"
differ=$(paste -d' ' "$w/farm.framemd5" "$w/one.framemd5" |
         awk '{ if ($6 != $12) printf "%s%d", n++ ? " " : "", NR }')
[ "$(sound_md5 "$w/farm-long.mp4")" = "$(sound_md5 "$w/one-long.mp4")" ] ||
  fail "the joined sound differs from the one-process video's"
chunks=$(sed -n 's/^chunk \([0-9]*\): frames \([0-9]*\)-.*/\2/p' "$w"/long/logs/task-*.out | sort -n | tr '\n' ' ')
[ -z "$differ" ] ||
  fail "$(echo "$differ" | wc -w) of $frames lossless frames differ from the one-process video's: $differ (chunks start at $chunks; worst $(worst_psnr "$w/farm-long.mp4" "$w/one-long.mp4") dB PSNR)"
pictures="identical"
say "1. ${seconds} s of speech, $frames frames: 4 lossless chunks on Slurm in $((t1 - t0)) s, one process in $((t2 - t1)) s; sound identical, frames $pictures"

# 2. Default encoding (--crf 18), 3 chunks: within the encoder's noise.
t0=$(date +%s)
# An MP3, whose length farm-slurm.sh can only estimate (from its container).
ffmpeg -v error -f lavfi -i "aevalsrc=0.5*sin(2*PI*(300+20*t)*t):s=44100:d=20" -c:a libmp3lame "$w/short.mp3" ||
  fail "ffmpeg failed"
# shellcheck disable=SC2086
$farm --audio "$w/short.mp3" -o "$w/farm-short.mp4" --tasks 3 --posetalk "$posetalk" --workdir "$w/short" \
  --wait --poll 1 -- $small >/dev/null || fail "farm-slurm.sh --wait failed (default encoding)"
# shellcheck disable=SC2086
"$posetalk" -q synth --audio "$w/short.mp3" -o "$w/one-short.mp4" $small || fail "the one-process synth failed"
# shellcheck disable=SC2086
"$posetalk" -q synth --audio "$w/short.mp3" -o "$w/lossless-short.mp4" --crf 0 $small || fail "the lossless synth failed"
same_length "$w/farm-short.mp4" "$w/one-short.mp4"
between=$(worst_psnr "$w/farm-short.mp4" "$w/one-short.mp4") || fail "ffmpeg's psnr failed"
farm_truth=$(worst_psnr "$w/farm-short.mp4" "$w/lossless-short.mp4") || fail "ffmpeg's psnr failed"
one_truth=$(worst_psnr "$w/one-short.mp4" "$w/lossless-short.mp4") || fail "ffmpeg's psnr failed"
awk -v b="$between" 'BEGIN { exit !(b >= 40) }' ||
  fail "a chunked frame is $between dB (PSNR) from the one-process video's: more than the encoder's noise"
awk -v f="$farm_truth" -v o="$one_truth" 'BEGIN { exit !(f >= o - 1) }' ||
  fail "the chunks' worst frame is $farm_truth dB from the lossless frames, the one process's $one_truth dB"
[ "$(sound_md5 "$w/farm-short.mp4")" = "$(sound_md5 "$w/one-short.mp4")" ] || fail "the joined sound differs (crf 18)"
say "2. 20 s (MP3) in 3 chunks at crf 18: worst frame $between dB from the one process's; from the lossless frames: chunks $farm_truth dB, one process $one_truth dB; sound identical ($(( $(date +%s) - t0 )) s)"

# 3. A batch CSV in 2 sub-batches, one row broken: the one process's report and videos.
t0=$(date +%s)
mkdir "$w/jobs"
cat >"$w/jobs/jobs.csv" <<'EOF'
text,output,speaker,seed
# a comment, then a blank line: the line numbers must survive the split

"Hello, farm.",videos/hello.mp4,,1
,videos/broken.mp4,dana,
Good bye.,videos/bye.mp4,chen,2
EOF
cp "$w/jobs/jobs.csv" "$w/jobs/one.csv"
sed -i 's,videos/,one/,' "$w/jobs/one.csv"
mkdir "$w/jobs/videos" "$w/jobs/one"
tiny="-D camera.width=32 -D camera.height=32 -D samples=1 --preset ultrafast"
# shellcheck disable=SC2086
$farm --batch "$w/jobs/jobs.csv" --tasks 2 --posetalk "$posetalk" --workdir "$w/batch" --wait --poll 1 -- $tiny \
  >/dev/null 2>"$w/batch.err" && fail "farm-slurm.sh --wait succeeded with a broken row"
grep -Eq "array tasks without success: 2( |$)" "$w/batch.err" ||
  fail "farm-slurm.sh did not name sub-batch 2 as failed: $(cat "$w/batch.err")"
# shellcheck disable=SC2086
"$posetalk" -q synth --batch "$w/jobs/one.csv" --report "$w/one-report.csv" $tiny 2>/dev/null &&
  fail "the one-process batch succeeded with a broken row"
cut -d, -f1,3,5 "$w/batch/batch-report.csv" >"$w/a.txt"
cut -d, -f1,3,5 "$w/one-report.csv" >"$w/b.txt"
cmp -s "$w/a.txt" "$w/b.txt" || fail "the merged report differs from one process's: $(cat "$w/batch/batch-report.csv")"
[ "$(cut -d, -f1,2 "$w/a.txt" | tr '\n' ' ')" = "item,status 4,done 5,failed 6,done " ] ||
  fail "the merged report: $(cat "$w/batch/batch-report.csv")"
sed 's,/videos/,/one/,' "$w/batch/batch-report.csv" | cut -d, -f2 >"$w/a.txt"
cut -d, -f2 "$w/one-report.csv" >"$w/b.txt"
cmp -s "$w/a.txt" "$w/b.txt" || fail "the merged report's outputs are not the one process's: $(cat "$w/batch/batch-report.csv")"
for v in hello bye; do
  [ "$(video_md5 "$w/jobs/videos/$v.mp4")" = "$(video_md5 "$w/jobs/one/$v.mp4")" ] || fail "videos/$v.mp4 differs from one process's"
done
[ -z "$(find "$w/jobs" -name '.jobs.*')" ] || fail "the sub-batch CSVs are left: $(ls -a "$w/jobs")"
say "3. batch of 3 rows in 2 sub-batches: the one process's report and videos; the broken row reported, --wait exit 1 ($(( $(date +%s) - t0 )) s)"

# 4. Every chunk fails: --wait must come back with exit 1, naming them.
t0=$(date +%s)
# shellcheck disable=SC2086
$farm --audio "$w/short.mp3" -o "$w/never.mp4" --tasks 3 --posetalk "$posetalk" --workdir "$w/broken" --wait --poll 1 \
  -- --speaker nobody $small >/dev/null 2>"$w/broken.err" && fail "farm-slurm.sh --wait succeeded with failing chunks"
grep -q "final job [0-9]* ended CANCELLED" "$w/broken.err" || fail "the final job was not cancelled: $(cat "$w/broken.err")"
grep -q "array tasks without success: 1 2 3" "$w/broken.err" || fail "the failed tasks are not named: $(cat "$w/broken.err")"
[ ! -e "$w/never.mp4" ] || fail "a video was written from failed chunks"
say "4. failing chunks: the final job cancelled, --wait exit 1, tasks named ($(( $(date +%s) - t0 )) s)"
