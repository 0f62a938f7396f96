#include "util/thread_pool.h"

#include <algorithm>
#include <utility>

namespace tessera {

// Which pool, if any, the current thread is running a body for: a nested parallelFor then
// runs inline with the thread's own index, so per-thread arrays stay private.
static thread_local const ThreadPool* tl_pool = nullptr;
static thread_local uint32_t tl_thread = 0;

ThreadPool::ThreadPool(uint32_t threads) : size_(std::max(threads, 1u))
{
    workers_.reserve(size_ - 1);
    for (uint32_t t = 1; t < size_; ++t) workers_.emplace_back([this, t] { workerMain(t); });
}

ThreadPool::~ThreadPool()
{
    {
        std::lock_guard lock(mutex_);
        stopping_ = true;
    }
    wake_.notify_all();
    for (std::thread& t : workers_) t.join();
}

void ThreadPool::parallelFor(size_t count, size_t min_chunk, const Body& body)
{
    if (count == 0) return;
    if (tl_pool == this) {
        body(0, count, tl_thread);
        return;
    }
    min_chunk = std::max<size_t>(min_chunk, 1);
    if (size_ == 1 || count <= min_chunk) {
        body(0, count, 0);
        return;
    }
    std::lock_guard call(call_mutex_);
    {
        std::lock_guard lock(mutex_);
        body_ = &body;
        count_ = count;
        // About four chunks per thread: enough to even out uneven chunks, few enough that
        // the shared counter is not contended.
        chunk_ = std::max(min_chunk, (count + size_t(size_) * 4 - 1) / (size_t(size_) * 4));
        next_.store(0, std::memory_order_relaxed);
        error_ = nullptr;
        busy_ = size_ - 1;
        ++generation_;
    }
    wake_.notify_all();
    const ThreadPool* outer_pool = std::exchange(tl_pool, this);
    uint32_t outer_thread = std::exchange(tl_thread, 0u);
    runChunks(0);
    tl_pool = outer_pool;
    tl_thread = outer_thread;
    std::exception_ptr error;
    {
        std::unique_lock lock(mutex_);
        done_.wait(lock, [&] { return busy_ == 0; });
        body_ = nullptr;
        error = std::exchange(error_, nullptr);
    }
    if (error) std::rethrow_exception(error);
}

void ThreadPool::workerMain(uint32_t thread)
{
    tl_pool = this;
    tl_thread = thread;
    uint64_t seen = 0;
    for (;;) {
        {
            std::unique_lock lock(mutex_);
            wake_.wait(lock, [&] { return stopping_ || generation_ != seen; });
            if (stopping_) return;
            seen = generation_;
        }
        runChunks(thread);
        bool last;
        {
            std::lock_guard lock(mutex_);
            last = --busy_ == 0;
        }
        if (last) done_.notify_one();
    }
}

void ThreadPool::runChunks(uint32_t thread)
{
    // count_, chunk_ and body_ are stable for the whole job: written before generation_ under
    // mutex_, cleared only after every worker has left (busy_ == 0).
    for (;;) {
        size_t begin = next_.fetch_add(chunk_, std::memory_order_relaxed);
        if (begin >= count_) return;
        try {
            (*body_)(begin, std::min(begin + chunk_, count_), thread);
        } catch (...) {
            std::lock_guard lock(mutex_);
            if (!error_) error_ = std::current_exception();
            next_.store(count_, std::memory_order_relaxed);  // hand out nothing more
        }
    }
}

}  // namespace tessera
