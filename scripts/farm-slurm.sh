#!/bin/sh
# posetalk on a Slurm cluster: one long speech rendered as a job array of
# chunks (`posetalk synth --frames a-b`), joined by a dependent job
# (`posetalk mux --concat ... --audio SPEECH`) into the video one process
# would make; or a batch CSV (`posetalk synth --batch`) split into sub-batches,
# one per array task, their reports merged by the dependent job.
# docs/farm.md says how the chunks join exactly and how the same scripts run
# under PBS, SGE, HTCondor, Kubernetes or GNU parallel. Run with --help.
set -eu

me=farm-slurm.sh
usage() {
  cat <<'EOF'
Usage: farm-slurm.sh [OPTIONS] --audio SPEECH -o OUT.mp4 [-- SYNTH_OPTIONS...]
       farm-slurm.sh [OPTIONS] --batch JOBS.csv [-- SYNTH_OPTIONS...]

Renders posetalk videos on a Slurm cluster with one job array and one
dependent final job, and prints their ids (ARRAY_JOB=... and FINAL_JOB=... on
stdout, so `eval "$(farm-slurm.sh ...)"` sets them).

With --audio: the speech's timeline (its length times the frame rate) is cut
into --tasks chunks of consecutive frames; array task k runs
  posetalk synth --audio SPEECH --frames a-b -o WORKDIR/parts/part-k.mp4 SYNTH_OPTIONS
and the final job, once every task has succeeded (afterok), runs
  posetalk mux --concat WORKDIR/parts/part-*.mp4 --audio SPEECH -o OUT.mp4
If a task fails, Slurm cancels the final job (--kill-on-invalid-dep=yes).

With --batch: the CSV's rows (see `posetalk synth --help`) are split into
--tasks sub-batches of consecutive rows; array task k runs
  posetalk synth --batch SUB-k.csv --report WORKDIR/reports/task-k.csv SYNTH_OPTIONS
where SUB-k.csv is a copy of JOBS.csv, written beside it (so its relative
paths mean the same), with every row but task k's commented out. The final
job (afterany) merges the reports into --report and fails if any item failed.

Options:
  --audio FILE          the speech (any file FFmpeg reads)
  -o, --output FILE     with --audio: the MP4 to write
  --batch FILE          a jobs CSV for `posetalk synth --batch`
  --tasks N             array tasks: chunks of the speech (default 4), or
                        sub-batches of the CSV (default: one per row)
  -p, --partition NAME  the Slurm partition (default: the cluster's default)
  --posetalk PATH       the posetalk binary, as the nodes see it (default:
                        $POSETALK, else posetalk on PATH, else this checkout's
                        build/posetalk)
  --workdir DIR         job scripts, parts, reports and logs (default:
                        ./posetalk-farm-DATE-PID); every node must see it, and
                        the speech, the CSV and the output, at the same paths
  --report FILE         with --batch: the merged report (default:
                        WORKDIR/batch-report.csv)
  --cpus-per-task N     CPUs of each array task (default 1); posetalk runs with
                        --threads N unless SYNTH_OPTIONS set --threads (the
                        bytes do not depend on it; outside Slurm the job
                        scripts take $POSETALK_THREADS, else 1)
  --max-running N       at most N array tasks at once (--array=1-T%N)
  --sbatch-option OPT   one more sbatch option for every job, e.g.
                        --sbatch-option=--time=1:00:00 (repeatable)
  --frames-total N      with --audio: the timeline's frame count (default:
                        measured, with ffprobe if present, else with posetalk)
  --resume              with --audio: keep the parts already in WORKDIR
                        (a part exists only once complete); with --batch,
                        pass `--resume` to synth after `--` instead
  --clean               with --audio: delete the parts once joined
  --wait                block until the final job has ended; exit 0 only if
                        it completed, else name the failed tasks and their logs
  --poll SECONDS        how often --wait asks Slurm (default 5)
  --dry-run             write the job scripts and print the sbatch commands,
                        but submit nothing (the scripts also run elsewhere:
                        `sh WORKDIR/task.sh K`, then `sh WORKDIR/final.sh`)
  -h, --help            this text

SYNTH_OPTIONS (after --) go to every `posetalk synth`, e.g.
  -- --speaker dana --seed 3 --crf 0 -D samples=8 --width 640 --height 480
Every chunk is made with the same settings; --fps also sets the frame count,
and --audio-bitrate reaches the join too. Not allowed there: --audio, --text,
-o, --frames, --batch, --report (this script sets them).

Example:
  scripts/farm-slurm.sh --audio talk.wav -o talk.mp4 --tasks 8 -p render --wait -- --speaker dana
EOF
}

die() { echo "$me: $*" >&2; exit 2; }
# A word quoted for sh: 'it'\''s'
q() { printf "'%s'" "$(printf '%s' "$1" | sed "s/'/'\\\\''/g")"; }
# An absolute path (the file need not exist; its folder must).
abspath() {
  d=$(dirname -- "$1"); [ -d "$d" ] || die "$1: no folder $d"
  printf '%s/%s' "$(cd -- "$d" && pwd)" "$(basename -- "$1")"
}
whole() { case $2 in ''|*[!0-9]*) die "$1 $2: expected a whole number";; esac
          [ "$2" -ge 1 ] || die "$1 $2: expected at least 1"; }

audio="" output="" batch="" tasks="" partition="" posetalk="" workdir="" report=""
cpus=1 max_running="" sbatch_extra="" frames_total="" resume="" clean="" wait="" poll=5 dry_run=""
need() { [ $# -ge 2 ] || die "$1 needs a value (see --help)"; }
while [ $# -gt 0 ]; do
  case $1 in
    -h|--help) usage; exit 0 ;;
    --) shift; break ;;
    --*=*) opt=${1%%=*} val=${1#*=}; shift; set -- "$opt" "$val" "$@"; continue ;;
    --audio) need "$@"; audio=$2; shift ;;
    -o|--output) need "$@"; output=$2; shift ;;
    --batch) need "$@"; batch=$2; shift ;;
    --tasks) need "$@"; whole "$1" "$2"; tasks=$2; shift ;;
    -p|--partition) need "$@"; partition=$2; shift ;;
    --posetalk) need "$@"; posetalk=$2; shift ;;
    --workdir) need "$@"; workdir=$2; shift ;;
    --report) need "$@"; report=$2; shift ;;
    --cpus-per-task) need "$@"; whole "$1" "$2"; cpus=$2; shift ;;
    --max-running) need "$@"; whole "$1" "$2"; max_running=$2; shift ;;
    --sbatch-option) need "$@"; sbatch_extra="$sbatch_extra $(q "$2")"; shift ;;
    --frames-total) need "$@"; whole "$1" "$2"; frames_total=$2; shift ;;
    --resume) resume=1 ;;
    --clean) clean=1 ;;
    --wait) wait=1 ;;
    --poll) need "$@"; whole "$1" "$2"; poll=$2; shift ;;
    --dry-run) dry_run=1 ;;
    *) die "unknown option $1 (see --help; synth's options go after --)" ;;
  esac
  shift
done

# What is left are synth's options: quoted for the job scripts, and the ones
# the join needs picked out.
synth_opts="" fps=30 mux_opts="" has_threads=""
while [ $# -gt 0 ]; do
  a=$1 v=""
  case $a in
    --*=*) v=${a#*=}; a=${a%%=*} ;;
  esac
  case $a in
    --audio|--text|-o|--output|--frames|--batch|--report)
      die "synth option $a: this script sets it (see --help)" ;;
    --fps|--audio-bitrate|--threads)
      if [ -z "$v" ]; then [ $# -ge 2 ] || die "synth option $a needs a value"; v=$2; shift; fi
      case $a in
        --fps) fps=$v ;;  # the join takes it from the parts
        --audio-bitrate) mux_opts="$mux_opts --audio-bitrate $(q "$v")" ;;
        --threads) has_threads=1 ;;
      esac
      synth_opts="$synth_opts $a $(q "$v")" ;;
    *) synth_opts="$synth_opts $(q "$1")" ;;
  esac
  shift
done

if [ -n "$batch" ]; then
  if [ -n "$audio" ] || [ -n "$output" ]; then die "give --batch, or --audio with -o, not both"; fi
  [ -f "$batch" ] || die "--batch $batch: no such file"
  mode="batch"
else
  [ -n "$audio" ] || die "give --audio SPEECH -o OUT.mp4, or --batch JOBS.csv (see --help)"
  [ -n "$output" ] || die "--audio needs -o OUT.mp4"
  [ -f "$audio" ] || die "--audio $audio: no such file"
  [ -z "$report" ] || die "--report is for --batch"
  mode="audio"
fi

# The binary, as an absolute path the job scripts can name.
if [ -z "$posetalk" ]; then
  if [ -n "${POSETALK:-}" ]; then posetalk=$POSETALK
  elif command -v posetalk >/dev/null 2>&1; then posetalk=$(command -v posetalk)
  elif [ -x "$(dirname -- "$0")/../build/posetalk" ]; then posetalk=$(dirname -- "$0")/../build/posetalk
  else die "no posetalk binary: give --posetalk PATH (or put posetalk on PATH)"
  fi
fi
case $posetalk in */*) ;; *) p=$(command -v "$posetalk") || die "--posetalk $posetalk: not found"; posetalk=$p ;; esac
posetalk=$(abspath "$posetalk")
[ -x "$posetalk" ] || die "--posetalk $posetalk: not an executable file"

if [ -z "$dry_run" ]; then
  command -v sbatch >/dev/null 2>&1 || die "no sbatch: is this a Slurm submit host? (Debian: scripts/install-deps.sh installs slurm-wlm)"
fi

[ -n "$workdir" ] || workdir=posetalk-farm-$(date +%Y%m%d-%H%M%S)-$$
mkdir -p "$workdir/logs" "$workdir/status" || die "--workdir $workdir: cannot make it"
workdir=$(cd -- "$workdir" && pwd)
rm -f "$workdir"/status/task-*

if [ "$mode" = audio ]; then
  audio=$(abspath "$audio")
  output=$(abspath "$output")
  if [ -z "$frames_total" ]; then
    # The last chunk runs to the end ("a-"), so the count need not be exact:
    # ceil(duration x fps) from ffprobe, less 0.2 s when the file is not PCM
    # (a compressed file's container duration can exceed what it decodes to
    # by its encoder's padding; a chunk must not start past the end).
    fps_value=$(echo "$fps" | awk -F/ '{ v = NF == 2 ? $1 / $2 : $1; if ($0 == "29.97") v = 30000 / 1001;
                                        if ($0 == "59.94") v = 60000 / 1001; if ($0 == "23.976") v = 24000 / 1001;
                                        printf "%.12f", v }')
    if command -v ffprobe >/dev/null 2>&1; then
      seconds=$(ffprobe -v error -show_entries format=duration -of default=noprint_wrappers=1:nokey=1 "$audio") ||
        die "--audio $audio: ffprobe cannot read it"
      codec=$(ffprobe -v error -select_streams a:0 -show_entries stream=codec_name -of default=noprint_wrappers=1:nokey=1 "$audio")
      case $codec in pcm_*) margin=0 ;; *) margin=0.2 ;; esac
      frames_total=$(echo "$seconds $fps_value $margin" | awk '{ f = $1 * $2; n = int(f); if (f - n > 1e-6) n++;
                                                             n -= int($3 * $2 + 0.999); print (n < 1 ? 1 : n) }')
    else
      # No FFmpeg tools here: ask posetalk, whose error for a range past the
      # end says how many frames the speech has.
      tmp=$(mktemp -d "${TMPDIR:-/tmp}/farm-slurm.XXXXXX")
      msg=$("$posetalk" synth --audio "$audio" --frames 2147483647- -o "$tmp/x.mp4" ${fps:+--fps "$fps"} \
            -D camera.width=16 -D camera.height=16 -D samples=1 2>&1 || true)
      rm -rf "$tmp"
      frames_total=$(printf '%s\n' "$msg" | sed -n 's/.*the speech has frames 1-\([0-9][0-9]*\).*/\1/p' | head -n 1)
      [ -n "$frames_total" ] || die "--audio $audio: cannot count its frames (no ffprobe; posetalk said: $msg); give --frames-total N"
    fi
    case $frames_total in ''|*[!0-9]*|0) die "--audio $audio: no frames (duration '${seconds:-?}' s)";; esac
  fi
  [ -n "$tasks" ] || tasks=4
  [ "$tasks" -le "$frames_total" ] || tasks=$frames_total
  mkdir -p "$workdir/parts"
  threads=""
  [ -n "$has_threads" ] || threads='--threads "${POSETALK_THREADS:-${SLURM_CPUS_PER_TASK:-1}}"'
  # Chunk k: frames floor((k-1)T/N)+1 .. floor(kT/N); the last to the end.
  ranges=$(awk -v T="$frames_total" -v N="$tasks" 'BEGIN { for (k = 1; k <= N; k++) {
             a = int((k - 1) * T / N) + 1; b = int(k * T / N); printf "    %d) frames=%d-%s ;;\n", k, a, k == N ? "" : b } }')
  parts=""
  k=1
  while [ "$k" -le "$tasks" ]; do parts="$parts $(q "$workdir/parts/part-$k.mp4")"; k=$((k + 1)); done

  cat >"$workdir/task.sh" <<EOF
#!/bin/sh
# Written by scripts/farm-slurm.sh: chunk k of $(q "$audio") ($frames_total frames in $tasks chunks).
# Run as a Slurm array task, or as \`sh task.sh K\` (K from 1) anywhere.
set -u
k=\${1:-\${SLURM_ARRAY_TASK_ID:-\${PBS_ARRAY_INDEX:-\${PBS_ARRAYID:-\${SGE_TASK_ID:-}}}}}
[ -n "\$k" ] || { [ -n "\${JOB_COMPLETION_INDEX:-}" ] && k=\$((JOB_COMPLETION_INDEX + 1)); }
case \${k:-} in
$ranges
    *) echo "task.sh: no chunk '\${k:-}' (1-$tasks)" >&2; exit 2 ;;
esac
part=$(q "$workdir/parts")/part-\$k.mp4
status=$(q "$workdir/status")/task-\$k
if [ -n "$resume" ] && [ -s "\$part" ]; then
  echo "chunk \$k (frames \$frames): kept \$part"
  echo 0 >"\$status"; exit 0
fi
echo "chunk \$k: frames \$frames on \$(hostname)"
$(q "$posetalk") synth --audio $(q "$audio") --frames "\$frames" -o "\$part" $threads$synth_opts
rc=\$?
echo \$rc >"\$status"
exit \$rc
EOF

  cat >"$workdir/final.sh" <<EOF
#!/bin/sh
# Written by scripts/farm-slurm.sh: joins the $tasks chunks of $(q "$audio") into $(q "$output").
set -u
for p in $parts; do
  [ -s "\$p" ] || { echo "final.sh: \$p is missing; see the logs in" $(q "$workdir/logs") >&2; exit 1; }
done
$(q "$posetalk") mux --concat $parts --audio $(q "$audio") -o $(q "$output")$mux_opts || exit \$?
echo "joined $tasks chunks into" $(q "$output")
if [ -n "$clean" ]; then rm -f $parts; fi
EOF
  dependency=afterok
  what="$tasks chunks of $frames_total frames, the last to the end ($audio -> $output)"
else
  batch=$(abspath "$batch")
  [ -n "$report" ] || report=$workdir/batch-report.csv
  report=$(abspath "$report")
  mkdir -p "$workdir/reports"
  # Data rows: not blank, not a # comment, after the header (as readBatch).
  datarule='{ t = $0; sub(/\r$/, "", t); gsub(/^[ \t]+|[ \t]+$/, "", t) } t == "" || substr(t, 1, 1) == "#" { next }'
  rows=$(awk "$datarule"' { n++ } END { print (n > 0 ? n - 1 : 0) }' "$batch")
  [ "$rows" -ge 1 ] || die "--batch $batch: no rows after the header"
  [ -n "$tasks" ] || tasks=$rows
  [ "$tasks" -le "$rows" ] || tasks=$rows
  tag=$(basename -- "$workdir")
  dir=$(dirname -- "$batch") name=$(basename -- "$batch" .csv)
  subs=""
  k=1
  while [ "$k" -le "$tasks" ]; do
    sub="$dir/.$name.$tag.task-$k.csv"
    # Rows floor((k-1)R/N)+1 .. floor(kR/N) of R kept, the others commented
    # out: the same folder, so the same paths, and the same line numbers.
    awk -v k="$k" -v N="$tasks" -v R="$rows" '
      BEGIN { lo = int((k - 1) * R / N) + 1; hi = int(k * R / N) }
      { t = $0; sub(/\r$/, "", t); gsub(/^[ \t]+|[ \t]+$/, "", t)
        if (t == "" || substr(t, 1, 1) == "#") { print; next }
        i = n++
        if (i == 0 || (i >= lo && i <= hi)) print; else print "#" $0 }' \
      "$batch" >"$sub" || die "--batch $batch: cannot write $sub beside it (the sub-batches must be in its folder)"
    subs="$subs $(q "$sub")"
    k=$((k + 1))
  done
  threads=""
  [ -n "$has_threads" ] || threads='--threads "${POSETALK_THREADS:-${SLURM_CPUS_PER_TASK:-1}}"'
  cat >"$workdir/task.sh" <<EOF
#!/bin/sh
# Written by scripts/farm-slurm.sh: sub-batch k of $(q "$batch") ($rows rows in $tasks sub-batches).
# Run as a Slurm array task, or as \`sh task.sh K\` (K from 1) anywhere.
set -u
k=\${1:-\${SLURM_ARRAY_TASK_ID:-\${PBS_ARRAY_INDEX:-\${PBS_ARRAYID:-\${SGE_TASK_ID:-}}}}}
[ -n "\$k" ] || { [ -n "\${JOB_COMPLETION_INDEX:-}" ] && k=\$((JOB_COMPLETION_INDEX + 1)); }
case \${k:-} in
  [1-9]|[1-9]*[0-9]) [ "\$k" -le $tasks ] || { echo "task.sh: no sub-batch \$k (1-$tasks)" >&2; exit 2; } ;;
  *) echo "task.sh: no sub-batch '\${k:-}' (1-$tasks)" >&2; exit 2 ;;
esac
echo "sub-batch \$k on \$(hostname)"
$(q "$posetalk") synth --batch $(q "$dir/.$name.$tag").task-\$k.csv --report $(q "$workdir/reports")/task-\$k.csv $threads$synth_opts
rc=\$?
echo \$rc >$(q "$workdir/status")/task-\$k
exit \$rc
EOF
  cat >"$workdir/final.sh" <<EOF
#!/bin/sh
# Written by scripts/farm-slurm.sh: merges the $tasks sub-batches' reports of $(q "$batch").
set -u
missing=0
tmp=$(q "$report").tmp
echo "item,output,status,seconds,frames,error" >"\$tmp"
k=1
while [ "\$k" -le $tasks ]; do
  r=$(q "$workdir/reports")/task-\$k.csv
  if [ -s "\$r" ]; then tail -n +2 "\$r" >>"\$tmp"
  else echo "final.sh: sub-batch \$k wrote no report; see the logs in" $(q "$workdir/logs") >&2; missing=\$((missing + 1)); fi
  k=\$((k + 1))
done
mv "\$tmp" $(q "$report")
rm -f $subs
count() { grep -Ec ",\$1,[0-9.]+,[0-9]+," $(q "$report"); }
ndone=\$(count done) skipped=\$(count skipped) failed=\$(count failed)
echo "batch: \$ndone done, \$skipped skipped, \$failed failed of $rows; sub-batches without a report: \$missing; report: "$(q "$report")
[ "\$failed" -eq 0 ] && [ "\$missing" -eq 0 ]
EOF
  dependency=afterany
  what="$rows rows of $batch in $tasks sub-batches (report: $report)"
fi
chmod +x "$workdir/task.sh" "$workdir/final.sh"

# The two submissions.
array=1-$tasks
[ -z "$max_running" ] || array="$array%$max_running"
common="--parsable --chdir=$(q "$workdir")${partition:+ --partition=$(q "$partition")}$sbatch_extra"
submit_array="sbatch $common --job-name=posetalk-farm --array=$array --cpus-per-task=$cpus --output=$(q "$workdir/logs")/task-%a.out $(q "$workdir/task.sh")"
submit_final="sbatch $common --job-name=posetalk-farm-final --dependency=$dependency:\$array_job --kill-on-invalid-dep=yes --output=$(q "$workdir/logs")/final.out $(q "$workdir/final.sh")"
if [ -n "$dry_run" ]; then
  echo "$me: would submit $what:" >&2
  echo "$submit_array"
  echo "$submit_final"
  exit 0
fi

echo "$me: submitting $what; work folder $workdir" >&2
array_job=$(eval "$submit_array") || die "sbatch of the job array failed"
array_job=${array_job%%;*}
if ! final_job=$(eval "$submit_final"); then
  scancel "$array_job" 2>/dev/null || true
  die "sbatch of the final job failed (job array $array_job cancelled)"
fi
final_job=${final_job%%;*}
echo "ARRAY_JOB=$array_job"
echo "FINAL_JOB=$final_job"
echo "$me: job array $array_job ($tasks tasks, logs $workdir/logs/task-K.out), final job $final_job (after$( [ $dependency = afterok ] && echo ok || echo any) of the array; log $workdir/logs/final.out)" >&2
[ -n "$wait" ] || exit 0

# --wait: poll the controller until the final job leaves the queue.
state_of() {  # JOBID -> its JobState, or nothing once the controller has forgotten it
  scontrol -o show job "$1" 2>/dev/null | sed -n 's/.* JobState=\([A-Z_]*\).*/\1/p' | head -n 1
}
state="" unknown=0
while :; do
  state=$(state_of "$final_job")
  case $state in
    PENDING|RUNNING|CONFIGURING|COMPLETING|SUSPENDED|REQUEUED|REQUEUE_HOLD|REQUEUE_FED|RESIZING|SIGNALING|STAGE_OUT) unknown=0 ;;
    "") # Purged already (MinJobAge), or the controller did not answer.
        state=$(sacct -n -X -P -j "$final_job" -o State 2>/dev/null | head -n 1 | cut -d' ' -f1)
        case $state in COMPLETED|FAILED|CANCELLED*|TIMEOUT|OUT_OF_MEMORY|NODE_FAIL|PREEMPTED|BOOT_FAIL|DEADLINE) break ;; esac
        unknown=$((unknown + 1))
        if [ "$unknown" -ge 12 ]; then
          state=UNKNOWN
          break
        fi ;;
    *) break ;;
  esac
  sleep "$poll"
done
failed=""
k=1
while [ "$k" -le "$tasks" ]; do
  rc=$(cat "$workdir/status/task-$k" 2>/dev/null || echo none)
  [ "$rc" = 0 ] || failed="$failed $k"
  k=$((k + 1))
done
if [ "$state" = COMPLETED ]; then
  if [ "$mode" = audio ]; then echo "$me: done: $output" >&2; else echo "$me: done: report $report" >&2; fi
  exit 0
fi
echo "$me: final job $final_job ended $state" >&2
[ -z "$failed" ] || echo "$me: array tasks without success:$failed (logs: $workdir/logs/task-K.out)" >&2
echo "$me: final job's log: $workdir/logs/final.out" >&2
exit 1
