#pragma once
// One frame's pixel message from a worker to another, streamed through a byte ring
// (byte_ring.h): a fixed-size PieceHeader naming the frame and the rectangles, then each
// rectangle's RGBA8 rows, top row first, rectangle after rectangle. A sender's region meets
// each of the receiver's tiles in at most one rectangle, so a message has at most kMaxRanks.
// The encoder and decoder keep their place, so a message moves in as many pieces as the
// ring's free space and filled bytes allow.

#include <cstdint>
#include <span>
#include <type_traits>

#include "transport/byte_ring.h"
#include "transport/membership.h"
#include "util/image.h"
#include "util/pixel_rect.h"

namespace tessera {

inline constexpr uint64_t kPieceMagic = 0x32454350534554ull;  // "TESPCE2"

struct PieceHeader {
    uint64_t magic;
    uint64_t ticket;       // ticketOf(epoch, frame)
    uint32_t sender;
    uint32_t rect_count;
    uint64_t pixel_bytes;  // the rectangles' areas times 4
    PixelRect rects[kMaxRanks];  // canvas pixels; the first rect_count are used
};
static_assert(std::is_trivially_copyable_v<PieceHeader> && sizeof(PieceHeader) == 32 + 16 * kMaxRanks);

// Where a message's pixel bytes are: the rectangle, the row in it and the byte in that row.
struct PixelCursor {
    uint32_t rect = 0, row = 0;
    uint64_t in_row = 0;
    // Moves on by `bytes` (at most the rest of the row) through rectangles of `rects`.
    void advance(uint64_t bytes, std::span<const PixelRect> rects)
    {
        in_row += bytes;
        if (in_row < uint64_t(rects[rect].width) * 4) return;
        in_row = 0;
        if (++row == rects[rect].height) {
            row = 0;
            ++rect;
        }
    }
};

class PieceEncoder {
public:
    // Starts the message of `rects` (at most kMaxRanks, each inside source_rect) of `source`, an
    // image covering source_rect. `source` must stay alive until done().
    void start(uint64_t ticket, uint32_t sender, std::span<const PixelRect> rects, const ImageRgba8& source,
               const PixelRect& source_rect);
    // Writes as much of the rest as the ring takes; returns the bytes written.
    size_t pump(ByteRingWriter& ring);
    // Writes as much of the rest as `out` holds (the whole message into a buffer of
    // totalBytes(), for a transport that sends messages whole); returns the bytes written.
    size_t fill(std::span<std::byte> out);
    bool done() const { return offset_ == total_; }
    uint64_t pixelBytes() const { return header_.pixel_bytes; }
    uint64_t totalBytes() const { return total_; }  // header and pixels

private:

    PieceHeader header_{};
    const ImageRgba8* source_ = nullptr;
    PixelRect source_rect_;
    uint64_t total_ = 0, offset_ = 0;
    PixelCursor at_;
};

// Where a receiver puts what arrives: the tiles it assembles this frame.
struct TileTargets {
    std::span<const PixelRect> tiles;     // canvas pixels of each tile
    std::span<ImageRgba8* const> images;  // tiles[i].width x tiles[i].height each
    std::span<uint64_t> covered;          // optional: pixels received per tile, added to
};

class PieceDecoder {
public:
    // Expects `sender`'s message of `ticket`, to paste into `targets` (which must stay alive).
    void start(uint64_t ticket, uint32_t sender, TileTargets targets);
    // Reads as much as the ring holds, up to the message's end; returns the bytes read.
    // Throws TransportError when the message is not what was expected or lands outside the tiles.
    size_t pump(ByteRingReader& ring);
    // The same from `in` (a whole message that arrived in one piece): returns the bytes read.
    size_t drain(std::span<const std::byte> in);
    bool done() const { return header_done_ && offset_ == total_; }
    // The message's rectangles, once its header has arrived.
    std::span<const PixelRect> rects() const { return {header_.rects, header_done_ ? header_.rect_count : 0u}; }
    uint64_t pixelBytes() const { return header_done_ ? header_.pixel_bytes : 0; }

private:
    void checkHeader();

    uint64_t ticket_ = 0;
    uint32_t sender_ = 0;
    TileTargets targets_;
    PieceHeader header_{};
    bool header_done_ = false;
    uint32_t tile_of_rect_[kMaxRanks] = {};
    uint64_t total_ = 0, offset_ = 0;
    PixelCursor at_;
};

}  // namespace tessera
