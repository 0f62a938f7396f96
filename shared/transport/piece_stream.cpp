#include "transport/piece_stream.h"

#include <algorithm>
#include <cassert>
#include <cstring>

#include <fmt/format.h>

namespace tessera {

void PieceEncoder::start(uint64_t ticket, uint32_t sender, std::span<const PixelRect> rects, const ImageRgba8& source,
                         const PixelRect& source_rect)
{
    // The caller's mistakes: caught here because they would read out of bounds.
    if (rects.size() > kMaxRanks) throw std::invalid_argument("piece message: more rectangles than ranks");
    if (source.width != source_rect.width || source.height != source_rect.height)
        throw std::invalid_argument(fmt::format("piece message: source image {}x{} for a {}x{} rect", source.width,
                                                source.height, source_rect.width, source_rect.height));
    header_ = PieceHeader{};  // value-initialised: no stray padding bytes go into the ring
    header_.magic = kPieceMagic;
    header_.ticket = ticket;
    header_.sender = sender;
    for (const PixelRect& r : rects) {
        if (r.empty() || !inside(r, source_rect))
            throw std::invalid_argument(fmt::format("piece message: rect {}x{} at ({}, {}) is empty or outside its source",
                                                    r.width, r.height, r.x, r.y));
        header_.rects[header_.rect_count++] = r;
        header_.pixel_bytes += r.area() * 4;
    }
    source_ = &source;
    source_rect_ = source_rect;
    total_ = sizeof(PieceHeader) + header_.pixel_bytes;
    offset_ = 0;
    at_ = {};
}

size_t PieceEncoder::fill(std::span<std::byte> out)
{
    size_t written = 0;
    if (offset_ < sizeof(PieceHeader)) {
        size_t n = std::min(out.size(), size_t(sizeof(PieceHeader) - offset_));
        std::memcpy(out.data(), reinterpret_cast<const std::byte*>(&header_) + offset_, n);
        written += n;
        offset_ += n;
    }
    const std::span<const PixelRect> rects(header_.rects, header_.rect_count);
    while (written < out.size() && offset_ < total_) {
        const PixelRect& r = rects[at_.rect];
        const uint8_t* row = source_->row(r.y - source_rect_.y + at_.row) + size_t(r.x - source_rect_.x) * 4;
        size_t n = size_t(std::min<uint64_t>(out.size() - written, uint64_t(r.width) * 4 - at_.in_row));
        std::memcpy(out.data() + written, row + at_.in_row, n);
        written += n;
        offset_ += n;
        at_.advance(n, rects);
    }
    return written;
}

size_t PieceEncoder::pump(ByteRingWriter& ring)
{
    size_t total = 0;
    while (!done()) {
        std::span<std::byte> space = ring.writable();
        if (space.empty()) break;
        size_t n = fill(space);
        ring.commit(n);
        total += n;
    }
    return total;
}

void PieceDecoder::start(uint64_t ticket, uint32_t sender, TileTargets targets)
{
    assert(targets.tiles.size() == targets.images.size());
    ticket_ = ticket;
    sender_ = sender;
    targets_ = targets;
    header_ = PieceHeader{};
    header_done_ = false;
    total_ = sizeof(PieceHeader);
    offset_ = 0;
    at_ = {};
}

void PieceDecoder::checkHeader()
{
    auto fail = [&](const std::string& why) {
        throw TransportError(fmt::format("piece from worker {}: {}", sender_, why));
    };
    if (header_.magic != kPieceMagic) fail(fmt::format("bad magic {:#018x}", header_.magic));
    if (header_.ticket != ticket_)
        fail(fmt::format("frame {} of epoch {} arrived, expected frame {} of epoch {}", frameOfTicket(header_.ticket),
                         epochOfTicket(header_.ticket), frameOfTicket(ticket_), epochOfTicket(ticket_)));
    if (header_.sender != sender_) fail(fmt::format("says it comes from worker {}", header_.sender));
    if (header_.rect_count > kMaxRanks) fail(fmt::format("{} rectangles", header_.rect_count));
    uint64_t bytes = 0;
    for (uint32_t i = 0; i < header_.rect_count; ++i) {
        const PixelRect& r = header_.rects[i];
        uint32_t t = 0;
        while (t < targets_.tiles.size() && !(inside(r, targets_.tiles[t]))) ++t;
        if (r.empty() || t == targets_.tiles.size())
            fail(fmt::format("{}x{} at ({}, {}) is empty or lies in none of this worker's tiles", r.width, r.height, r.x, r.y));
        tile_of_rect_[i] = t;
        if (t < targets_.covered.size()) targets_.covered[t] += r.area();
        bytes += r.area() * 4;  // each inside a tile of 32-bit sides: no overflow in 64 bits
    }
    if (bytes != header_.pixel_bytes) fail(fmt::format("says {} pixel bytes for rectangles of {}", header_.pixel_bytes, bytes));
    total_ = sizeof(PieceHeader) + bytes;
    header_done_ = true;
}

size_t PieceDecoder::drain(std::span<const std::byte> in)
{
    size_t read = 0;
    if (!header_done_) {
        size_t n = std::min(in.size(), size_t(sizeof(PieceHeader) - offset_));
        std::memcpy(reinterpret_cast<std::byte*>(&header_) + offset_, in.data(), n);
        read += n;
        offset_ += n;
        if (offset_ < sizeof(PieceHeader)) return read;
        checkHeader();
    }
    const std::span<const PixelRect> rects(header_.rects, header_.rect_count);
    while (read < in.size() && offset_ < total_) {
        const PixelRect& r = rects[at_.rect];
        const PixelRect& tile = targets_.tiles[tile_of_rect_[at_.rect]];
        ImageRgba8& image = *targets_.images[tile_of_rect_[at_.rect]];
        uint8_t* row = image.row(r.y - tile.y + at_.row) + size_t(r.x - tile.x) * 4;
        size_t n = size_t(std::min<uint64_t>(in.size() - read, uint64_t(r.width) * 4 - at_.in_row));
        std::memcpy(row + at_.in_row, in.data() + read, n);
        read += n;
        offset_ += n;
        at_.advance(n, rects);
    }
    return read;
}

size_t PieceDecoder::pump(ByteRingReader& ring)
{
    size_t total = 0;
    while (!done()) {
        std::span<const std::byte> bytes = ring.readable();
        if (bytes.empty()) break;
        size_t n = drain(bytes);
        ring.release(n);
        total += n;
    }
    return total;
}

}  // namespace tessera
