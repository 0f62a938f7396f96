#include "transport/ring_buffer.h"

#include <cassert>
#include <memory>
#include <new>

#include <fmt/format.h>

namespace tessera {

namespace {

constexpr uint64_t kRingMagic = 0x31474e4952534554;  // "TESRING1"

constexpr size_t alignUp(size_t value, size_t alignment) { return (value + alignment - 1) / alignment * alignment; }

size_t headerBytes() { return alignUp(sizeof(RingHeader), kCacheLine); }
size_t slotStride(size_t slot_bytes) { return alignUp(sizeof(SlotHeader) + slot_bytes, kCacheLine); }

}  // namespace

size_t RingBuffer::bytesFor(uint32_t slots, size_t slot_bytes)
{
    return headerBytes() + size_t(slots) * slotStride(slot_bytes);
}

void RingBuffer::initialize(void* memory, uint32_t slots, size_t slot_bytes)
{
    assert(reinterpret_cast<uintptr_t>(memory) % kCacheLine == 0);
    assert(slots >= 2 && slot_bytes >= 1);
    RingHeader* header = std::construct_at(static_cast<RingHeader*>(memory));
    header->slot_count = slots;
    header->reserved = 0;
    header->slot_bytes = slot_bytes;
    header->slot_stride = slotStride(slot_bytes);
    header->head.store(0, std::memory_order_relaxed);
    header->tail.store(0, std::memory_order_relaxed);
    header->data_available.store(0, std::memory_order_relaxed);
    header->space_available.store(0, std::memory_order_relaxed);
    // Last, so that a half-made ring never looks valid (processes attach after this returns).
    std::atomic_ref<uint64_t>(header->magic).store(kRingMagic, std::memory_order_release);
}

RingBuffer::RingBuffer(void* memory, std::string label)
    : header_(std::launder(static_cast<RingHeader*>(memory))), label_(std::move(label))
{
    // The other side's process wrote this: check before trusting any size in it.
    if (reinterpret_cast<uintptr_t>(memory) % kCacheLine != 0)
        throw TransportError(fmt::format("{}: memory not 64-byte aligned", label_));
    if (std::atomic_ref<uint64_t>(header_->magic).load(std::memory_order_acquire) != kRingMagic)
        throw TransportError(fmt::format("{}: not an initialised ring (bad magic)", label_));
    if (header_->slot_count < 2 || header_->slot_bytes == 0 || header_->slot_stride != slotStride(header_->slot_bytes))
        throw TransportError(fmt::format("{}: corrupt header ({} slots of {} bytes)", label_, header_->slot_count,
                                         header_->slot_bytes));
}

std::byte* RingBuffer::slot(uint64_t index) const
{
    auto* base = reinterpret_cast<std::byte*>(header_) + headerBytes();
    return base + size_t(index % header_->slot_count) * header_->slot_stride;
}

void RingBuffer::failWait(WaitResult result, std::chrono::milliseconds timeout, const char* what) const
{
    if (result == WaitResult::Aborted) throw SyncError(fmt::format("{}: aborted while waiting for {}", label_, what));
    throw SyncError(fmt::format("{}: timed out after {} ms waiting for {}", label_, timeout.count(), what));
}

std::span<std::byte> RingBuffer::beginWrite(std::chrono::milliseconds timeout, const WaitContext& context)
{
    assert(!writing_);
    // relaxed: only this process writes head.
    uint64_t head = header_->head.load(std::memory_order_relaxed);
    // SYNC POINT acquire on tail: pairs with the consumer's release in endRead(), so its
    // reads of the slot are done before we overwrite it.
    auto has_space = [&] { return head - header_->tail.load(std::memory_order_acquire) < header_->slot_count; };
    WaitResult result = waitUntil(header_->space_available, has_space, timeout, context);
    if (result != WaitResult::Ok) failWait(result, timeout, "space (receiver not reading)");
    writing_ = true;
    return {slot(head) + sizeof(SlotHeader), size_t(header_->slot_bytes)};
}

void RingBuffer::commitWrite(size_t bytes)
{
    assert(writing_ && bytes <= header_->slot_bytes);
    writing_ = false;
    uint64_t head = header_->head.load(std::memory_order_relaxed);
    reinterpret_cast<SlotHeader*>(slot(head))->bytes = bytes;
    // SYNC POINT release on head: pairs with the consumer's acquire in beginRead(); the
    // slot's contents and size are visible before the new head is.
    header_->head.store(head + 1, std::memory_order_release);
    // release: a consumer that sees the new word value also sees the new head.
    header_->data_available.fetch_add(1, std::memory_order_release);
    wakeAll(header_->data_available);
}

std::span<const std::byte> RingBuffer::beginRead(std::chrono::milliseconds timeout, const WaitContext& context)
{
    assert(!reading_);
    // relaxed: only this process writes tail.
    uint64_t tail = header_->tail.load(std::memory_order_relaxed);
    uint64_t head = 0;
    // SYNC POINT acquire on head: pairs with the producer's release in commitWrite().
    auto has_data = [&] { return (head = header_->head.load(std::memory_order_acquire)) != tail; };
    WaitResult result = waitUntil(header_->data_available, has_data, timeout, context);
    if (result != WaitResult::Ok) failWait(result, timeout, "data (sender not writing)");
    if (head - tail > header_->slot_count)
        throw TransportError(fmt::format("{}: corrupt indices (head {}, tail {})", label_, head, tail));
    const std::byte* message = slot(tail);
    uint64_t bytes = reinterpret_cast<const SlotHeader*>(message)->bytes;
    if (bytes > header_->slot_bytes)
        throw TransportError(fmt::format("{}: message of {} bytes in a {}-byte slot", label_, bytes, header_->slot_bytes));
    reading_ = true;
    return {message + sizeof(SlotHeader), size_t(bytes)};
}

void RingBuffer::endRead()
{
    assert(reading_);
    reading_ = false;
    uint64_t tail = header_->tail.load(std::memory_order_relaxed);
    // SYNC POINT release on tail: pairs with the producer's acquire in beginWrite(); our
    // reads of the slot happen before it may be reused.
    header_->tail.store(tail + 1, std::memory_order_release);
    // release: a producer that sees the new word value also sees the new tail.
    header_->space_available.fetch_add(1, std::memory_order_release);
    wakeAll(header_->space_available);
}

void RingBuffer::wakeWaiters()
{
    wakeAll(header_->data_available);
    wakeAll(header_->space_available);
}

}  // namespace tessera
