#!/usr/bin/env bash
# Keeps the kernel's movable work off the loop CPU, the runtime half of an RT host's CPU
# isolation (the boot half, isolcpus= / nohz_full=, needs a reboot and is not done here).
#
#   launch/rt-host.sh apply [--cpu N]   move it off CPU N (default: the last CPU, where the
#                                       launcher's default placement puts the 1 kHz loop)
#   launch/rt-host.sh undo              put everything back as it was before `apply`
#   launch/rt-host.sh status [--cpu N]  what may still run on CPU N
#
# `apply` moves, to the other CPUs: the unbound workqueues (their cpumask), every IRQ whose
# affinity may be set, and every kernel thread that may run on CPU N and on others (per-CPU
# threads, bound to CPU N alone, stay). It also has each block device complete its requests
# on the CPU that issued them (rq_affinity 2): the disk's one interrupt may be fixed on CPU N
# (a managed IRQ), and with the CPUs sharing a cache the kernel completes there (measured:
# a 200 MB direct write from CPU 0 ran its ~800 block softirqs on CPU 1 with rq_affinity 1,
# on CPU 0 with 2; the hard interrupts stay on CPU 1). User processes stay where they are:
# moved off CPU N, a shell's children (the launcher among them) would see one CPU, and the
# launcher's default placement would fall back to unpinned (a soak showed it). Needs root.
# Found on 2026-12-18 with a kernel trace of a 600 s soak (`aerobot-bench loop
# --kernel-trace`): DAMON's kdamond and the unbound kworkers ran on the loop CPU for up to
# 1.6 ms at a time in non-preemptible kernel code, with the physics (SCHED_FIFO 82) woken and
# waiting, and the block device's interrupts landed there.
# The previous settings are kept in $AEROBOT_RT_HOST_STATE (default
# /run/aerobot-rt-host.state) for `undo`. Exit status: 0 done, 1 failed, 2 bad arguments.
set -euo pipefail

STATE=${AEROBOT_RT_HOST_STATE:-/run/aerobot-rt-host.state}
WQ=/sys/devices/virtual/workqueue/cpumask

usage() {
    sed -n '4,8p' "$0" | sed 's/^# \{0,1\}//' >&2
    exit 2
}

cmd=${1:-}
[ -n "$cmd" ] || usage
shift
ncpu=$(nproc --all)
cpu=$((ncpu - 1))
while [ $# -gt 0 ]; do
    case $1 in
    --cpu)
        [ $# -ge 2 ] || usage
        cpu=$2
        shift 2
        ;;
    *) echo "rt-host.sh: unknown argument '$1'" >&2; usage ;;
    esac
done
if ! [[ $cpu =~ ^[0-9]+$ ]] || [ "$cpu" -ge "$ncpu" ]; then
    echo "rt-host.sh: --cpu $cpu: expected a CPU number below $ncpu" >&2
    exit 2
fi
if [ "$ncpu" -lt 2 ]; then
    echo "rt-host.sh: one CPU: there is no other CPU to move the kernel's work to" >&2
    exit 1
fi

# Hex mask of every CPU but $cpu (as the kernel writes it: no 0x, no leading zeros).
all=$(((1 << ncpu) - 1))
housekeeping=$(printf '%x' $((all & ~(1 << cpu))))

# `true` if the hex mask $1 contains CPU $cpu.
has_cpu() {
    local m=${1//,/}
    (((16#$m >> cpu) & 1))
}

kernel_threads() {
    # Children of kthreadd (pid 2), and kthreadd itself.
    ps -eo pid=,ppid= | awk '$1 == 2 || $2 == 2 { print $1 }'
}

# The CPU mask of task $1 (hex), or nothing if it is gone.
mask_of() {
    { taskset -p "$1" 2>/dev/null || true; } | awk '{ print $NF }'
}

status() {
    echo "loop CPU $cpu; the others: mask $housekeeping"
    [ -r "$WQ" ] && echo "unbound workqueues: cpumask $(cat "$WQ")"
    local n=0 on=0
    for f in /proc/irq/[0-9]*/smp_affinity; do
        n=$((n + 1))
        has_cpu "$(cat "$f")" && on=$((on + 1))
    done
    echo "IRQs that may use CPU $cpu: $on of $n"
    local movable=0 bound=0 pid mask
    for pid in $(kernel_threads); do
        mask=$(mask_of "$pid")
        [ -n "$mask" ] && has_cpu "$mask" || continue
        if [ "$((16#${mask//,/}))" -eq "$((1 << cpu))" ]; then
            bound=$((bound + 1))
        else
            movable=$((movable + 1))
        fi
    done
    echo "kernel threads on CPU $cpu: $movable that may also run elsewhere, $bound bound to it"
    for f in /sys/block/*/queue/rq_affinity; do
        [ -r "$f" ] && echo "$f: $(cat "$f")"
    done
    if [ -e "$STATE" ]; then echo "applied: $STATE"; else echo "not applied"; fi
}

apply() {
    if [ -e "$STATE" ]; then
        echo "rt-host.sh: already applied ($STATE exists); run 'undo' first" >&2
        exit 1
    fi
    if [ "$(id -u)" -ne 0 ]; then
        echo "rt-host.sh: apply needs root" >&2
        exit 1
    fi
    # Global, for the trap: whatever happens from here, what was changed is kept for `undo`.
    tmp=$(mktemp "${STATE}.XXXXXX")
    trap 'mv -f "$tmp" "$STATE"' EXIT
    local irqs=0 irqs_kept=0 threads=0 threads_kept=0 queues=0 f old pid mask
    if [ -w "$WQ" ]; then
        old=$(cat "$WQ")
        echo "wq $old" >>"$tmp"
        echo "$housekeeping" >"$WQ"
    fi
    for f in /proc/irq/[0-9]*/smp_affinity; do
        old=$(cat "$f")
        has_cpu "$old" || continue
        if echo "$housekeeping" >"$f" 2>/dev/null; then
            echo "irq $f $old" >>"$tmp"
            irqs=$((irqs + 1))
        else
            irqs_kept=$((irqs_kept + 1))
        fi
    done
    for pid in $(kernel_threads); do
        mask=$(mask_of "$pid")
        [ -n "$mask" ] && has_cpu "$mask" || continue
        [ "$((16#${mask//,/}))" -ne "$((1 << cpu))" ] || continue
        if taskset -p "$housekeeping" "$pid" >/dev/null 2>&1; then
            echo "task $pid $mask" >>"$tmp"
            threads=$((threads + 1))
        else
            threads_kept=$((threads_kept + 1))
        fi
    done
    for f in /sys/block/*/queue/rq_affinity; do
        [ -w "$f" ] || continue
        old=$(cat "$f")
        [ "$old" != 2 ] || continue
        if echo 2 >"$f" 2>/dev/null; then
            echo "rq $f $old" >>"$tmp"
            queues=$((queues + 1))
        fi
    done
    mv "$tmp" "$STATE"
    trap - EXIT
    echo "rt-host: CPU $cpu kept for the loop: unbound workqueues on mask $housekeeping," \
        "$irqs IRQs moved ($irqs_kept refused), $threads kernel threads moved" \
        "($threads_kept refused), $queues block queues completing on the issuing CPU; 'launch/rt-host.sh undo' restores"
}

undo() {
    if [ ! -e "$STATE" ]; then
        echo "rt-host.sh: nothing to undo ($STATE does not exist)"
        return
    fi
    local kind a b failed=0
    while read -r kind a b; do
        case $kind in
        wq) echo "$a" >"$WQ" || failed=$((failed + 1)) ;;
        irq | rq) echo "$b" >"$a" 2>/dev/null || failed=$((failed + 1)) ;;
        # A thread that has exited since is not a failure.
        task) [ -d "/proc/$a" ] && { taskset -p "$b" "$a" >/dev/null 2>&1 || failed=$((failed + 1)); } ;;
        esac
    done <"$STATE"
    rm -f "$STATE"
    echo "rt-host: restored ($failed settings could not be)"
    [ "$failed" -eq 0 ]
}

case $cmd in
apply) apply ;;
undo) undo ;;
status) status ;;
-h | --help) usage ;;
*) echo "rt-host.sh: unknown command '$cmd'" >&2; usage ;;
esac
