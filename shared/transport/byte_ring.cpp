#include "transport/byte_ring.h"

#include <algorithm>
#include <cassert>

#include <fmt/format.h>

namespace tessera {

std::span<std::byte> ByteRingWriter::writable()
{
    // SYNC POINT acquire on consumed: pairs with the consumer's release in release(); the bytes
    // it gave back are no longer read once we see the counter.
    uint64_t consumed = consumed_->load(std::memory_order_acquire);
    if (consumed > written_ || written_ - consumed > capacity_)
        throw TransportError(fmt::format("byte ring: consumer at {} bytes, producer at {}, capacity {}", consumed, written_,
                                         capacity_));
    uint64_t free = capacity_ - (written_ - consumed);
    uint64_t at = written_ % capacity_;
    return {data_ + at, size_t(std::min(free, capacity_ - at))};
}

void ByteRingWriter::commit(size_t bytes)
{
    written_ += bytes;
    // SYNC POINT release on produced: pairs with the consumer's acquire in readable(); the
    // bytes written before are visible to it once it sees the counter.
    produced_->store(written_, std::memory_order_release);
}

std::span<const std::byte> ByteRingReader::readable()
{
    // SYNC POINT acquire on produced: pairs with the producer's release in commit().
    uint64_t produced = produced_->load(std::memory_order_acquire);
    if (produced < read_ || produced - read_ > capacity_)
        throw TransportError(fmt::format("byte ring: producer at {} bytes, consumer at {}, capacity {}", produced, read_,
                                         capacity_));
    uint64_t at = read_ % capacity_;
    return {data_ + at, size_t(std::min(produced - read_, capacity_ - at))};
}

void ByteRingReader::release(size_t bytes)
{
    read_ += bytes;
    // SYNC POINT release on consumed: pairs with the producer's acquire in writable(); our
    // reads of these bytes are done before it may overwrite them.
    consumed_->store(read_, std::memory_order_release);
}

}  // namespace tessera
