#include "transport/exchange_segment.h"

#include <algorithm>
#include <cstring>
#include <memory>
#include <new>
#include <stdexcept>

#include <fmt/format.h>

#include "transport/piece_stream.h"
#include "util/align.h"

namespace tessera {

namespace {

constexpr uint64_t kMaxRingBytes = uint64_t(1) << 30;


uint64_t headerBytes() { return alignUp(sizeof(ExchangeHeader), kCacheLine); }

uint64_t slotBytesFor(uint32_t ranks, uint64_t ring_bytes)
{
    // No ring to itself: K - 1 rings a slot.
    return alignUp(sizeof(SlotHeader), kCacheLine) + 2 * uint64_t(ranks) * sizeof(PaddedCounter) + uint64_t(ranks - 1) * ring_bytes;
}

bool validSizes(uint32_t ranks, uint64_t ring_bytes)
{
    return ranks >= 1 && ranks <= kMaxRanks && ring_bytes >= kCacheLine && ring_bytes <= kMaxRingBytes &&
           ring_bytes % kCacheLine == 0;
}

}  // namespace

uint64_t ringBytesFor(uint32_t workers, uint64_t tile_bytes)
{
    uint64_t per_sender = 8ull << 20;
    uint64_t ring = workers > 1 ? per_sender / (workers - 1) : 64;
    ring = std::clamp<uint64_t>(ring, 256ull << 10, 2ull << 20);
    ring = std::min<uint64_t>(ring, tile_bytes + sizeof(PieceHeader));
    return std::max<uint64_t>(64, (ring + 63) / 64 * 64);
}

size_t ExchangeSegment::bytesFor(uint32_t ranks, uint64_t ring_bytes)
{
    if (!validSizes(ranks, ring_bytes))
        throw std::invalid_argument(fmt::format("exchange: bad sizes ({} ranks, rings of {} bytes)", ranks, ring_bytes));
    return size_t(headerBytes() + 2 * uint64_t(ranks) * slotBytesFor(ranks, ring_bytes));
}

void ExchangeSegment::initialize(void* memory, size_t bytes, uint32_t ranks, uint64_t ring_bytes,
                                 std::chrono::milliseconds timeout)
{
    size_t needed = bytesFor(ranks, ring_bytes);
    if (bytes < needed) throw std::invalid_argument(fmt::format("exchange: {} bytes given, {} needed", bytes, needed));
    if (reinterpret_cast<uintptr_t>(memory) % kCacheLine != 0) throw std::invalid_argument("exchange: memory not 64-byte aligned");
    if (timeout.count() < 1 || timeout.count() > UINT32_MAX)
        throw std::invalid_argument(fmt::format("exchange: bad timeout {} ms", timeout.count()));
    std::memset(memory, 0, needed);
    ExchangeHeader* header = std::construct_at(static_cast<ExchangeHeader*>(memory));
    header->version = kExchangeVersion;
    header->ranks = ranks;
    header->ring_bytes = ring_bytes;
    header->slot_bytes = slotBytesFor(ranks, ring_bytes);
    header->total_bytes = needed;
    header->timeout_ms = uint32_t(timeout.count());
    // Last: a block without the magic is never taken for a finished one.
    std::atomic_ref<uint64_t>(header->magic).store(kExchangeMagic, std::memory_order_release);
}

ExchangeSegment::ExchangeSegment(void* memory, size_t bytes)
    : header_(std::launder(static_cast<ExchangeHeader*>(memory)))
{
    auto fail = [](const std::string& why) { throw TransportError("exchange segment: " + why); };
    if (reinterpret_cast<uintptr_t>(memory) % kCacheLine != 0) fail("memory not 64-byte aligned");
    if (bytes < headerBytes()) fail(fmt::format("block of {} bytes is too small for the header", bytes));
    uint64_t magic = std::atomic_ref<uint64_t>(header_->magic).load(std::memory_order_acquire);
    if (magic != kExchangeMagic) fail(fmt::format("bad magic {:#018x} (not initialised?)", magic));
    if (header_->version != kExchangeVersion)
        fail(fmt::format("protocol version {}, this program speaks {}", header_->version, kExchangeVersion));
    if (!validSizes(header_->ranks, header_->ring_bytes))
        fail(fmt::format("bad sizes ({} ranks, rings of {} bytes)", header_->ranks, header_->ring_bytes));
    size_t needed = bytesFor(header_->ranks, header_->ring_bytes);
    if (header_->total_bytes != needed || bytes < needed || header_->slot_bytes != slotBytesFor(header_->ranks, header_->ring_bytes))
        fail(fmt::format("size mismatch: header says {} bytes, layout needs {}, block has {}", header_->total_bytes,
                         needed, bytes));
    if (header_->timeout_ms == 0) fail("timeout of 0 ms");
    ranks_ = header_->ranks;
    ring_bytes_ = header_->ring_bytes;
    slot_bytes_ = header_->slot_bytes;
}

std::byte* ExchangeSegment::slotBase(uint32_t rank, uint32_t parity) const
{
    return reinterpret_cast<std::byte*>(header_) + headerBytes() + (uint64_t(rank) * 2 + parity) * slot_bytes_;
}

void ExchangeSegment::prepareSlot(uint32_t rank, uint32_t incarnation)
{
    if (rank >= ranks_) throw std::invalid_argument(fmt::format("exchange: no rank {} of {}", rank, ranks_));
    std::byte* base = slotBase(rank, incarnation % 2);
    // The counters and ring data start at zero; the ring bytes themselves need no clearing.
    std::memset(base, 0, alignUp(sizeof(SlotHeader), kCacheLine) + 2 * uint64_t(ranks_) * sizeof(PaddedCounter));
    SlotHeader* slot = std::construct_at(reinterpret_cast<SlotHeader*>(base));
    slot->rank = rank;
    slot->incarnation = incarnation;
    // release: whoever sees the magic sees the zeroed counters and the identity.
    std::atomic_ref<uint64_t>(slot->magic).store(kSlotMagic, std::memory_order_release);
}

SlotHeader& ExchangeSegment::slot(uint32_t rank, uint32_t incarnation) const
{
    if (rank >= ranks_) throw TransportError(fmt::format("exchange segment: no rank {} of {}", rank, ranks_));
    auto* slot = std::launder(reinterpret_cast<SlotHeader*>(slotBase(rank, incarnation % 2)));
    // acquire: pairs with the release in prepareSlot.
    uint64_t magic = std::atomic_ref<uint64_t>(slot->magic).load(std::memory_order_acquire);
    if (magic != kSlotMagic || slot->rank != rank || slot->incarnation != incarnation)
        throw StaleView(fmt::format("exchange segment: slot of worker {} does not hold incarnation {}", rank, incarnation));
    return *slot;
}

PaddedCounter* ExchangeSegment::consumed(uint32_t rank, uint32_t incarnation) const
{
    slot(rank, incarnation);
    return std::launder(reinterpret_cast<PaddedCounter*>(slotBase(rank, incarnation % 2) + alignUp(sizeof(SlotHeader), kCacheLine)));
}

PaddedCounter* ExchangeSegment::produced(uint32_t rank, uint32_t incarnation) const
{
    return consumed(rank, incarnation) + ranks_;
}

std::byte* ExchangeSegment::ringData(uint32_t rank, uint32_t incarnation, uint32_t receiver) const
{
    slot(rank, incarnation);
    if (receiver >= ranks_ || receiver == rank)
        throw TransportError(fmt::format("exchange segment: no ring from rank {} to rank {}", rank, receiver));
    uint32_t index = receiver < rank ? receiver : receiver - 1;
    return slotBase(rank, incarnation % 2) + alignUp(sizeof(SlotHeader), kCacheLine) + 2 * uint64_t(ranks_) * sizeof(PaddedCounter) +
           uint64_t(index) * ring_bytes_;
}

}  // namespace tessera
