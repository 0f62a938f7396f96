#include "transport/shm_transport.h"

#include <cassert>
#include <cstring>
#include <memory>
#include <new>
#include <stdexcept>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

namespace tessera {

namespace {

constexpr uint32_t kSlots = 2;             // frame f+1 is written while f is read
constexpr uint32_t kMaxPieceSide = 65536;  // keeps every size below well inside 64 bits

size_t slotBytesFor(uint32_t width, uint32_t height) { return sizeof(PieceHeader) + size_t(width) * height * 4; }
size_t headerBytes() { return sizeof(ShmTransportHeader); }
size_t ringBytes(size_t slot_bytes) { return RingBuffer::bytesFor(kSlots, slot_bytes); }

// Ring s -> r among K*(K-1): each sender's K-1 rings in a row, the receiver's index with
// the sender itself skipped.
size_t ringIndex(uint32_t sender, uint32_t receiver, uint32_t workers)
{
    return size_t(sender) * (workers - 1) + (receiver < sender ? receiver : receiver - 1);
}

uint32_t participantsOf(SyncPoint point, uint32_t workers) { return point == SyncPoint::Render ? workers : workers + 1; }

const char* nameOf(SyncPoint point)
{
    switch (point) {
    case SyncPoint::Camera: return "camera";
    case SyncPoint::Render: return "render";
    case SyncPoint::Display: return "display";
    }
    return "?";
}

void checkSizes(uint32_t workers, uint32_t width, uint32_t height)
{
    if (workers < 1 || workers > kShmMaxWorkers || width < 1 || width > kMaxPieceSide || height < 1 ||
        height > kMaxPieceSide)
        throw std::invalid_argument(fmt::format("shm transport: bad sizes ({} workers, pieces of {}x{})", workers,
                                                width, height));
}

}  // namespace

size_t ShmTransport::bytesFor(uint32_t workers, uint32_t max_piece_width, uint32_t max_piece_height)
{
    checkSizes(workers, max_piece_width, max_piece_height);
    size_t rings = size_t(workers) * (workers - 1);
    return headerBytes() + rings * ringBytes(slotBytesFor(max_piece_width, max_piece_height));
}

void ShmTransport::initialize(void* memory, size_t bytes, uint32_t workers, uint32_t max_piece_width,
                              uint32_t max_piece_height, std::chrono::milliseconds timeout)
{
    size_t needed = bytesFor(workers, max_piece_width, max_piece_height);
    if (bytes < needed) throw std::invalid_argument(fmt::format("shm transport: {} bytes given, {} needed", bytes, needed));
    if (reinterpret_cast<uintptr_t>(memory) % kCacheLine != 0)
        throw std::invalid_argument("shm transport: memory not 64-byte aligned");
    if (timeout.count() < 1 || timeout.count() > UINT32_MAX)
        throw std::invalid_argument(fmt::format("shm transport: bad timeout {} ms", timeout.count()));

    ShmTransportHeader* header = std::construct_at(static_cast<ShmTransportHeader*>(memory));
    header->version = kShmTransportVersion;
    header->workers = workers;
    header->max_piece_width = max_piece_width;
    header->max_piece_height = max_piece_height;
    header->total_bytes = needed;
    header->slot_bytes = slotBytesFor(max_piece_width, max_piece_height);
    header->timeout_ms = uint32_t(timeout.count());
    header->abort_flag.store(0, std::memory_order_relaxed);
    for (SyncPoint point : {SyncPoint::Camera, SyncPoint::Render, SyncPoint::Display})
        header->barriers[size_t(point)].barrier.init(participantsOf(point, workers));
    auto* rings = static_cast<std::byte*>(memory) + headerBytes();
    size_t ring_bytes = ringBytes(header->slot_bytes);
    for (size_t i = 0; i < size_t(workers) * (workers - 1); ++i)
        RingBuffer::initialize(rings + i * ring_bytes, kSlots, header->slot_bytes);
    // Last: a block without the magic is never taken for a finished one.
    std::atomic_ref<uint64_t>(header->magic).store(kShmTransportMagic, std::memory_order_release);
}

ShmTransport::ShmTransport(void* memory, size_t bytes, uint32_t rank, std::function<void()> poll)
    : header_(std::launder(static_cast<ShmTransportHeader*>(memory)))
{
    auto fail = [](const std::string& why) { throw TransportError("shm transport: " + why); };
    if (reinterpret_cast<uintptr_t>(memory) % kCacheLine != 0) fail("memory not 64-byte aligned");
    if (bytes < headerBytes()) fail(fmt::format("block of {} bytes is too small for the header", bytes));
    uint64_t magic = std::atomic_ref<uint64_t>(header_->magic).load(std::memory_order_acquire);
    if (magic != kShmTransportMagic) fail(fmt::format("bad magic {:#018x} (not initialised?)", magic));
    if (header_->version != kShmTransportVersion)
        fail(fmt::format("protocol version {}, this program speaks {}", header_->version, kShmTransportVersion));
    workers_ = header_->workers;
    try {
        checkSizes(workers_, header_->max_piece_width, header_->max_piece_height);
    } catch (const std::invalid_argument& e) {
        fail(e.what());
    }
    size_t needed = bytesFor(workers_, header_->max_piece_width, header_->max_piece_height);
    if (header_->total_bytes != needed || bytes < needed)
        fail(fmt::format("size mismatch: header says {} bytes, layout needs {}, block has {}", header_->total_bytes,
                         needed, bytes));
    if (header_->slot_bytes != slotBytesFor(header_->max_piece_width, header_->max_piece_height))
        fail(fmt::format("slot size {} does not match pieces of {}x{}", header_->slot_bytes, header_->max_piece_width,
                         header_->max_piece_height));
    if (header_->timeout_ms == 0) fail("timeout of 0 ms");
    for (SyncPoint point : {SyncPoint::Camera, SyncPoint::Render, SyncPoint::Display}) {
        uint32_t participants = header_->barriers[size_t(point)].barrier.participants.load(std::memory_order_relaxed);
        if (participants != participantsOf(point, workers_))
            fail(fmt::format("{} barrier for {} participants, expected {}", nameOf(point), participants,
                             participantsOf(point, workers_)));
    }
    if (rank > workers_) fail(fmt::format("rank {} of {} workers and a coordinator", rank, workers_));

    rank_ = rank;
    timeout_ = std::chrono::milliseconds(header_->timeout_ms);
    max_piece_pixels_ = size_t(header_->max_piece_width) * header_->max_piece_height;
    context_.abort_flag = &header_->abort_flag;
    context_.poll = std::move(poll);
    auto* rings = static_cast<std::byte*>(memory) + headerBytes();
    size_t ring_bytes = ringBytes(header_->slot_bytes);
    rings_.reserve(size_t(workers_) * (workers_ - 1));
    for (uint32_t s = 0; s < workers_; ++s) {
        for (uint32_t r = 0; r < workers_; ++r) {
            if (s == r) continue;
            assert(rings_.size() == ringIndex(s, r, workers_));
            rings_.emplace_back(rings + rings_.size() * ring_bytes, fmt::format("ring {}->{}", s, r));
            if (rings_.back().slotCount() != kSlots || rings_.back().slotBytes() != header_->slot_bytes)
                fail(fmt::format("ring {}->{} has {} slots of {} bytes, expected {} of {}", s, r,
                                 rings_.back().slotCount(), rings_.back().slotBytes(), kSlots, header_->slot_bytes));
        }
    }
    spdlog::debug("{}: attached to shm transport ({} workers, pieces up to {}x{}, timeout {} ms)", who(), workers_,
                  header_->max_piece_width, header_->max_piece_height, header_->timeout_ms);
}

std::string ShmTransport::who() const
{
    return isCoordinator() ? std::string("coordinator") : fmt::format("worker {}", rank_);
}

RingBuffer& ShmTransport::ring(uint32_t sender, uint32_t receiver)
{
    return rings_[ringIndex(sender, receiver, workers_)];
}

void ShmTransport::barrier(SyncPoint point)
{
    if (isCoordinator() && point == SyncPoint::Render)
        throw std::invalid_argument("shm transport: the coordinator takes no part in the render barrier");
    BarrierResult result = header_->barriers[size_t(point)].barrier.wait(timeout_, context_);
    if (result == BarrierResult::TimedOut)
        throw SyncError(fmt::format("{}: timed out after {} ms waiting for the {} barrier", who(), timeout_.count(),
                                    nameOf(point)));
    if (result == BarrierResult::Aborted)
        throw SyncError(fmt::format("{}: aborted while waiting for the {} barrier", who(), nameOf(point)));
}

void ShmTransport::sendPiece(uint32_t receiver, uint64_t frame, const PixelRect& rect, const ImageRgba8& source,
                             const PixelRect& source_rect)
{
    // The caller's mistakes: caught here because they would write out of bounds.
    if (isCoordinator() || receiver >= workers_ || receiver == rank_)
        throw std::invalid_argument(fmt::format("{}: cannot send a piece to {}", who(), receiver));
    if (source.width != source_rect.width || source.height != source_rect.height)
        throw std::invalid_argument(fmt::format("{}: source image {}x{} for a {}x{} rect", who(), source.width,
                                                source.height, source_rect.width, source_rect.height));
    PixelRect piece = rect.empty() ? PixelRect{} : rect;
    if (!piece.empty() && (!inside(piece, source_rect) || piece.area() > max_piece_pixels_))
        throw std::invalid_argument(fmt::format("{}: piece {}x{} at ({}, {}) outside its source or too large", who(),
                                                piece.width, piece.height, piece.x, piece.y));

    RingBuffer& out = ring(rank_, receiver);
    std::span<std::byte> slot = out.beginWrite(timeout_, context_);
    size_t row_bytes = size_t(piece.width) * 4;
    PieceHeader header{};  // value-initialised: no stray padding bytes go into the block
    header.frame = frame;
    header.sender = rank_;
    header.x = piece.x;
    header.y = piece.y;
    header.width = piece.width;
    header.height = piece.height;
    header.pixel_bytes = row_bytes * piece.height;
    std::memcpy(slot.data(), &header, sizeof(header));
    std::byte* pixels = slot.data() + sizeof(PieceHeader);
    for (uint32_t r = 0; r < piece.height; ++r) {
        const uint8_t* row = source.row(piece.y - source_rect.y + r) + size_t(piece.x - source_rect.x) * 4;
        std::memcpy(pixels + r * row_bytes, row, row_bytes);
    }
    out.commitWrite(sizeof(PieceHeader) + header.pixel_bytes);
}

PixelRect ShmTransport::receivePiece(uint32_t sender, uint64_t frame, ImageRgba8& target, const PixelRect& target_rect)
{
    if (isCoordinator() || sender >= workers_ || sender == rank_)
        throw std::invalid_argument(fmt::format("{}: cannot receive a piece from {}", who(), sender));
    if (target.width != target_rect.width || target.height != target_rect.height)
        throw std::invalid_argument(fmt::format("{}: target image {}x{} for a {}x{} rect", who(), target.width,
                                                target.height, target_rect.width, target_rect.height));

    RingBuffer& in = ring(sender, rank_);
    std::span<const std::byte> message = in.beginRead(timeout_, context_);
    auto fail = [&](const std::string& why) {
        throw TransportError(fmt::format("{}: piece from worker {}: {}", who(), sender, why));
    };
    if (message.size() < sizeof(PieceHeader)) fail(fmt::format("message of {} bytes has no header", message.size()));
    PieceHeader header;
    std::memcpy(&header, message.data(), sizeof(header));
    if (header.frame != frame) fail(fmt::format("frame {} arrived, expected frame {}", header.frame, frame));
    if (header.sender != sender) fail(fmt::format("says it comes from worker {}", header.sender));
    PixelRect piece{header.x, header.y, header.width, header.height};
    uint64_t row_bytes = uint64_t(piece.width) * 4;
    if (piece.empty()) {
        if (piece != PixelRect{} || header.pixel_bytes != 0 || message.size() != sizeof(PieceHeader))
            fail("malformed empty piece");
    } else {
        // Both factors below 2^32: no overflow in 64 bits.
        if (header.pixel_bytes != row_bytes * piece.height || message.size() != sizeof(PieceHeader) + header.pixel_bytes)
            fail(fmt::format("{}x{} piece in a message of {} bytes", piece.width, piece.height, message.size()));
        if (!inside(piece, target_rect))
            fail(fmt::format("{}x{} at ({}, {}) is outside the target {}x{} at ({}, {})", piece.width, piece.height,
                             piece.x, piece.y, target_rect.width, target_rect.height, target_rect.x, target_rect.y));
    }
    const std::byte* pixels = message.data() + sizeof(PieceHeader);
    for (uint32_t r = 0; r < piece.height; ++r) {
        uint8_t* row = target.row(piece.y - target_rect.y + r) + size_t(piece.x - target_rect.x) * 4;
        std::memcpy(row, pixels + r * row_bytes, size_t(row_bytes));
    }
    in.endRead();
    return piece;
}

void ShmTransport::abort()
{
    // release: pairs with the acquire in isAborted().
    header_->abort_flag.store(1, std::memory_order_release);
    for (PaddedBarrier& padded : header_->barriers) padded.barrier.wakeWaiters();
    for (RingBuffer& r : rings_) r.wakeWaiters();
}

}  // namespace tessera
