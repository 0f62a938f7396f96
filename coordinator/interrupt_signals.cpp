#include "interrupt_signals.h"

#include <pthread.h>

#include <csignal>

namespace tessera {

namespace {

volatile std::sig_atomic_t g_interrupted = 0;
extern "C" void onInterrupt(int) { g_interrupted = 1; }
// Does nothing but interrupt the coordinator's futex sleep.
extern "C" void onChild(int) {}

}  // namespace

struct InterruptGuard::Saved {
    struct sigaction interrupt {};
    struct sigaction terminate {};
    struct sigaction child {};
};

InterruptGuard::InterruptGuard() : saved_(new Saved)
{
    g_interrupted = 0;
    struct sigaction action {};
    action.sa_handler = onInterrupt;
    sigemptyset(&action.sa_mask);
    sigaction(SIGINT, &action, &saved_->interrupt);
    sigaction(SIGTERM, &action, &saved_->terminate);
    struct sigaction child {};
    child.sa_handler = onChild;
    child.sa_flags = SA_NOCLDSTOP;  // no SA_RESTART: the sleep it interrupts returns
    sigemptyset(&child.sa_mask);
    sigaction(SIGCHLD, &child, &saved_->child);
}

InterruptGuard::~InterruptGuard()
{
    sigaction(SIGINT, &saved_->interrupt, nullptr);
    sigaction(SIGTERM, &saved_->terminate, nullptr);
    sigaction(SIGCHLD, &saved_->child, nullptr);
    delete saved_;
}

bool interruptRequested() { return g_interrupted != 0; }
void clearInterrupt() { g_interrupted = 0; }

void withInterruptSignalsBlocked(void (*start)(void*), void* context)
{
    sigset_t blocked, previous;
    sigemptyset(&blocked);
    for (int s : {SIGINT, SIGTERM, SIGCHLD}) sigaddset(&blocked, s);
    pthread_sigmask(SIG_BLOCK, &blocked, &previous);
    start(context);
    pthread_sigmask(SIG_SETMASK, &previous, nullptr);
}

}  // namespace tessera
