#pragma once
// A small pool of persistent threads for object-parallel loops (the balancer's footprint
// projection and strip counting, docs/algorithms.md 1: "object-parallel").
//
// parallelFor hands out chunks of [0, count) to the pool's threads and to the calling
// thread, which takes part and returns when every chunk is done. The `thread` argument of
// the body is in [0, size()) and unique among the bodies running at one time, so bodies can
// accumulate into per-thread arrays without atomics. An exception thrown by a body stops the
// handing out of further chunks and is rethrown on the caller (the first one, if several).
//
// Calls from several threads are serialised. A parallelFor started from inside a body runs
// inline on that thread (no deadlock, no extra parallelism).

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace tessera {

class ThreadPool {
public:
    using Body = std::function<void(size_t begin, size_t end, uint32_t thread)>;

    // `threads` counts the caller: 1 starts no thread and runs every loop inline; 0 is taken as 1.
    explicit ThreadPool(uint32_t threads);
    ~ThreadPool();
    ThreadPool(const ThreadPool&) = delete;
    ThreadPool& operator=(const ThreadPool&) = delete;

    uint32_t size() const { return size_; }

    // Calls body(begin, end, thread) on disjoint ranges that together cover [0, count) exactly
    // once. Ranges hold at least `min_chunk` indices (but the last); a loop of at most
    // `min_chunk` indices runs inline on the caller as one range, with thread 0.
    void parallelFor(size_t count, size_t min_chunk, const Body& body);

private:
    void workerMain(uint32_t thread);
    void runChunks(uint32_t thread);

    uint32_t size_;
    std::vector<std::thread> workers_;

    std::mutex call_mutex_;  // one parallelFor at a time
    std::mutex mutex_;       // guards everything below but next_
    std::condition_variable wake_;  // workers: a new job or stopping
    std::condition_variable done_;  // caller: busy_ reached 0
    uint64_t generation_ = 0;       // bumped per job, so a worker never runs one twice
    bool stopping_ = false;
    uint32_t busy_ = 0;             // workers still inside the current job
    const Body* body_ = nullptr;
    size_t count_ = 0;
    size_t chunk_ = 1;
    std::exception_ptr error_;
    // Relaxed: it only hands out disjoint ranges. The job's fields are published to the
    // workers by mutex_ (generation_), and their writes back to the caller by mutex_ (busy_).
    std::atomic<size_t> next_{0};
};

// Runs produce(i, out) for every i in [0, count) on the pool, where `out` is a std::vector<T>&
// to append to, and returns everything appended, in index order whatever the scheduling: the
// range is cut into fixed blocks, each filled by one thread, then concatenated.
template <typename T, typename Produce>
std::vector<T> parallelGather(ThreadPool& pool, size_t count, size_t min_chunk, Produce&& produce)
{
    size_t min_block = std::max<size_t>(min_chunk, 1);
    size_t blocks = std::max<size_t>(1, std::min<size_t>(size_t(pool.size()) * 4, count / min_block));
    std::vector<std::vector<T>> parts(blocks);
    pool.parallelFor(blocks, 1, [&](size_t begin, size_t end, uint32_t) {
        for (size_t b = begin; b < end; ++b) {
            size_t first = b * count / blocks, last = (b + 1) * count / blocks;
            parts[b].reserve(last - first);  // a filter's bound; pages never written are never touched
            for (size_t i = first; i < last; ++i) produce(i, parts[b]);
        }
    });
    if (blocks == 1) return std::move(parts[0]);
    size_t total = 0;
    for (const auto& p : parts) total += p.size();
    std::vector<T> out;
    out.reserve(total);
    for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
    return out;
}

// Sets `out` to make(i) for every i in [0, count) with keep(i), in index order, reusing its
// capacity (page faults on fresh memory are dear, docs/machine.md). Two passes over fixed
// blocks, count then write, so keep(i) runs twice: meant for cheap tests.
template <typename T, typename Keep, typename Make>
void parallelFilter(ThreadPool& pool, size_t count, size_t min_chunk, std::vector<T>& out, Keep&& keep, Make&& make)
{
    size_t min_block = std::max<size_t>(min_chunk, 1);
    size_t blocks = pool.size() == 1 ? 1 : std::min<size_t>(size_t(pool.size()) * 4, count / min_block);
    out.clear();
    if (blocks <= 1) {
        for (size_t i = 0; i < count; ++i)
            if (keep(i)) out.push_back(make(i));
        return;
    }
    std::vector<size_t> offsets(blocks + 1, 0);
    pool.parallelFor(blocks, 1, [&](size_t begin, size_t end, uint32_t) {
        for (size_t b = begin; b < end; ++b) {
            size_t n = 0;
            for (size_t i = b * count / blocks, last = (b + 1) * count / blocks; i < last; ++i) n += keep(i) ? 1 : 0;
            offsets[b + 1] = n;
        }
    });
    for (size_t b = 0; b < blocks; ++b) offsets[b + 1] += offsets[b];
    out.resize(offsets[blocks]);
    pool.parallelFor(blocks, 1, [&](size_t begin, size_t end, uint32_t) {
        for (size_t b = begin; b < end; ++b) {
            size_t o = offsets[b];
            for (size_t i = b * count / blocks, last = (b + 1) * count / blocks; i < last; ++i)
                if (keep(i)) out[o++] = make(i);
        }
    });
}

}  // namespace tessera
