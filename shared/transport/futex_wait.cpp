#include "transport/futex_wait.h"

#include <linux/futex.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <climits>

namespace tessera {

namespace {

uint32_t* futexAddress(const std::atomic<uint32_t>& word)
{
    // The kernel reads the word itself; atomic<uint32_t> is a bare uint32_t (static_assert).
    return reinterpret_cast<uint32_t*>(const_cast<std::atomic<uint32_t>*>(&word));
}

}  // namespace

void futexWait(const std::atomic<uint32_t>& word, uint32_t expected, std::chrono::nanoseconds timeout)
{
    if (timeout <= std::chrono::nanoseconds::zero()) return;
    timespec relative{};
    relative.tv_sec = time_t(timeout.count() / 1'000'000'000);
    relative.tv_nsec = long(timeout.count() % 1'000'000'000);
    // EAGAIN (value changed), ETIMEDOUT and EINTR all mean: go and look again.
    syscall(SYS_futex, futexAddress(word), FUTEX_WAIT, expected, &relative, nullptr, 0);
}

void wakeAll(std::atomic<uint32_t>& word)
{
    syscall(SYS_futex, futexAddress(word), FUTEX_WAKE, INT_MAX, nullptr, nullptr, 0);
}

}  // namespace tessera
