#pragma once
// Waiting across processes on a 32-bit word in shared memory: a short spin, then Linux
// futex sleeps of at most kWaitSlice, between which the waiter checks for an abort and
// calls its poll callback. The barrier and the ring buffer both wait through this.
//
// The futex calls are process-shared (no FUTEX_PRIVATE_FLAG): the kernel keys them by the
// physical page, so processes mapping the segment at different addresses meet.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>

namespace tessera {

static_assert(std::atomic<uint32_t>::is_always_lock_free && sizeof(std::atomic<uint32_t>) == 4,
              "futex words are plain 32-bit atomics in shared memory");

// Longest single sleep: how late an abort flag or the poll callback can be noticed.
inline constexpr std::chrono::milliseconds kWaitSlice{50};

// What a waiter watches besides its own condition. Both optional.
struct WaitContext {
    const std::atomic<uint32_t>* abort_flag = nullptr;  // in shared memory; non-zero = aborted
    std::function<void()> poll;  // called before each sleep; may throw (e.g. a partner died)
};

enum class WaitResult { Ok, TimedOut, Aborted };

// Sleeps while `word` holds `expected`, for at most `timeout`; returns early on a wake-up,
// a changed value or a signal. The caller re-checks its condition.
void futexWait(const std::atomic<uint32_t>& word, uint32_t expected, std::chrono::nanoseconds timeout);
// Wakes every process sleeping on `word`.
void wakeAll(std::atomic<uint32_t>& word);

inline bool isAborted(const WaitContext& context)
{
    // acquire: pairs with the release store in whoever aborts.
    return context.abort_flag && context.abort_flag->load(std::memory_order_acquire) != 0;
}

// Pause between polls of a condition another core is about to make true.
inline void spinPause()
{
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
}

// Waits until ready() is true. Whoever makes it true must change `word` (release) after
// doing so and then wakeAll(word); ready() reads its own atomics with acquire. Aborted
// wins over ready: once the run is aborted, every wait reports it. Exceptions from
// context.poll propagate.
template <typename Ready>
WaitResult waitUntil(const std::atomic<uint32_t>& word, Ready&& ready, std::chrono::milliseconds timeout,
                     const WaitContext& context)
{
    // Short: the partner is usually a few microseconds away, and a long spin would steal
    // the core it runs on (two cores, several processes here).
    constexpr int kSpins = 256;
    auto deadline = std::chrono::steady_clock::now() + timeout;
    if (isAborted(context)) return WaitResult::Aborted;
    for (int i = 0; i < kSpins; ++i) {
        if (ready()) return WaitResult::Ok;
        spinPause();
    }
    for (;;) {
        // Read the word before the condition: a change after this read makes the futex
        // call return at once instead of sleeping through it (acquire: see ready()).
        uint32_t seen = word.load(std::memory_order_acquire);
        if (isAborted(context)) return WaitResult::Aborted;
        if (ready()) return WaitResult::Ok;
        if (context.poll) context.poll();
        auto now = std::chrono::steady_clock::now();
        if (now >= deadline) return WaitResult::TimedOut;
        futexWait(word, seen, std::min<std::chrono::nanoseconds>(deadline - now, kWaitSlice));
    }
}

}  // namespace tessera
