#pragma once
// A barrier for processes, placed in shared memory (ALGORITHMS.md section 3: the camera,
// render and display synchronisations of every frame).
//
// Generation counting: each arrival increments `arrived`; the last one resets it and bumps
// `generation`, which the others wait on (spin, then futex). Reusable frame after frame.
//
// After a wait returned TimedOut or Aborted, or its poll callback threw, the barrier is
// broken (that participant's arrival stays counted): the run ends there. The fault-
// isolation work will init() it again for the survivors, once nobody waits on it.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <type_traits>

#include "transport/futex_wait.h"

namespace tessera {

using BarrierResult = WaitResult;

struct SharedBarrier {
    // Written: init() by the coordinator before any worker starts; then only through wait().
    std::atomic<uint32_t> participants;
    std::atomic<uint32_t> arrived;     // arrivals in the current generation
    std::atomic<uint32_t> generation;  // futex word: bumped when everyone has arrived

    // Not concurrent with wait(). participants >= 1.
    void init(uint32_t participant_count);
    // Arrives and waits until all participants of this generation have arrived, at most
    // `timeout`; each participant calls it once a generation. Aborted if
    // context.abort_flag is set (before or while waiting); exceptions of context.poll
    // propagate.
    BarrierResult wait(std::chrono::milliseconds timeout, const WaitContext& context);
    // Wakes the waiters so that they look at their abort flag now rather than within kWaitSlice.
    void wakeWaiters() { wakeAll(generation); }
};

static_assert(std::is_standard_layout_v<SharedBarrier> && std::atomic<uint32_t>::is_always_lock_free);

}  // namespace tessera
