#pragma once
// Ctrl-C and SIGTERM in the coordinator: while an InterruptGuard lives they set a flag instead
// of killing the process mid-frame, so that the command stops its workers and removes its
// shared memory before it exits; SIGCHLD interrupts its sleeps, so that a worker's death is
// seen at once. The previous handlers come back afterwards.

#include <stdexcept>
#include <type_traits>

namespace tessera {

// Ctrl-C or SIGTERM ended the command (workers stopped, shared memory removed).
class Interrupted : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

class InterruptGuard {
public:
    InterruptGuard();  // clears the flag
    ~InterruptGuard();
    InterruptGuard(const InterruptGuard&) = delete;
    InterruptGuard& operator=(const InterruptGuard&) = delete;

private:
    struct Saved;
    Saved* saved_;
};

// Whether Ctrl-C or SIGTERM came since the innermost guard was made (or clearInterrupt()).
bool interruptRequested();
void clearInterrupt();

// Runs `start` with SIGINT, SIGTERM and SIGCHLD blocked: the threads it starts inherit the
// mask, so that those signals reach the main thread and wake its waits.
void withInterruptSignalsBlocked(void (*start)(void*), void* context);
template <typename Start>
void withInterruptSignalsBlocked(Start&& start)
{
    using Callable = std::remove_reference_t<Start>;
    withInterruptSignalsBlocked([](void* s) { (*static_cast<Callable*>(s))(); }, static_cast<void*>(&start));
}

}  // namespace tessera
