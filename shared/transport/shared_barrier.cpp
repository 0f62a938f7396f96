#include "transport/shared_barrier.h"

#include <cassert>

namespace tessera {

void SharedBarrier::init(uint32_t participant_count)
{
    assert(participant_count >= 1);
    participants.store(participant_count, std::memory_order_relaxed);
    arrived.store(0, std::memory_order_relaxed);
    // release: a process that sees this generation sees the reset fields above.
    generation.store(0, std::memory_order_release);
}

BarrierResult SharedBarrier::wait(std::chrono::milliseconds timeout, const WaitContext& context)
{
    if (isAborted(context)) return BarrierResult::Aborted;
    // Our generation cannot move before we arrive (it needs our arrival), so reading it
    // first is safe. acquire: pairs with the release bump that ended our previous wait.
    uint32_t my_generation = generation.load(std::memory_order_acquire);
    // acq_rel: the last arriver must see everything the others did before arriving, and
    // they see everything it did through the generation bump below.
    uint32_t count = arrived.fetch_add(1, std::memory_order_acq_rel) + 1;
    if (count >= participants.load(std::memory_order_relaxed)) {
        // Reset before the bump: nobody arrives for the next generation before seeing it.
        arrived.store(0, std::memory_order_relaxed);
        // SYNC POINT release: pairs with the acquire load of the waiters in waitUntil.
        generation.fetch_add(1, std::memory_order_release);
        wakeAll(generation);
        return BarrierResult::Ok;
    }
    return waitUntil(
        generation, [&] { return generation.load(std::memory_order_acquire) != my_generation; }, timeout, context);
}

}  // namespace tessera
