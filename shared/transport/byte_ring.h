#pragma once
// A single-producer single-consumer byte stream through a ring of `capacity` bytes in shared
// memory: one per ordered pair of workers carries the frame exchange's pixel messages
// (docs/algorithms.md section 2 [design]). Messages are streamed, so a ring much smaller than a
// message still carries it: the producer writes while there is room, the consumer reads while
// there are bytes, and both run their ends of every ring in the same loop (shm_transport).
//
// The counters count bytes since the last reset and never wrap (64 bits); byte n sits at
// n % capacity. `produced` is the producer's alone to write, `consumed` the consumer's; each
// lives in its own process's slot (exchange_segment.h). Both are reset to 0 only while the
// other side is known not to touch the ring (between epochs, ordered by the barriers).

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "transport/transport_error.h"

namespace tessera {

class ByteRingWriter {
public:
    ByteRingWriter() = default;
    ByteRingWriter(std::byte* data, uint64_t capacity, std::atomic<uint64_t>* produced, const std::atomic<uint64_t>* consumed)
        : data_(data), capacity_(capacity), produced_(produced), consumed_(consumed),
          written_(produced->load(std::memory_order_relaxed))
    {
    }
    // The free bytes that follow each other in memory (up to the ring's end), maybe none.
    // Throws TransportError when the consumer's counter is impossible.
    std::span<std::byte> writable();
    // Publishes the first `bytes` of the last writable() span.
    void commit(size_t bytes);

private:
    std::byte* data_ = nullptr;
    uint64_t capacity_ = 0;
    std::atomic<uint64_t>* produced_ = nullptr;
    const std::atomic<uint64_t>* consumed_ = nullptr;
    uint64_t written_ = 0;  // our own counter's value: nobody else writes it
};

class ByteRingReader {
public:
    ByteRingReader() = default;
    ByteRingReader(const std::byte* data, uint64_t capacity, const std::atomic<uint64_t>* produced,
                   std::atomic<uint64_t>* consumed)
        : data_(data), capacity_(capacity), produced_(produced), consumed_(consumed),
          read_(consumed->load(std::memory_order_relaxed))
    {
    }
    // The published bytes that follow each other in memory, maybe none. Throws TransportError
    // when the producer's counter is impossible (behind us, or more than a ring ahead).
    std::span<const std::byte> readable();
    // Gives the first `bytes` of the last readable() span back to the producer.
    void release(size_t bytes);

private:
    const std::byte* data_ = nullptr;
    uint64_t capacity_ = 0;
    const std::atomic<uint64_t>* produced_ = nullptr;
    std::atomic<uint64_t>* consumed_ = nullptr;
    uint64_t read_ = 0;  // our own counter's value
};

}  // namespace tessera
