#include "transport_scenarios.h"

#include <algorithm>
#include <random>
#include <stdexcept>
#include <string>
#include <tuple>

namespace tessera {

uint8_t pixelByte(uint32_t x, uint32_t y, uint64_t frame, uint32_t channel)
{
    return uint8_t((x * 7 + y * 13 + frame * 29 + channel * 101) ^ (x >> 3) ^ (y << 2));
}

ImageRgba8 filledImage(const PixelRect& rect, uint64_t frame)
{
    ImageRgba8 image(rect.width, rect.height);
    for (uint32_t y = 0; y < rect.height; ++y)
        for (uint32_t x = 0; x < rect.width; ++x)
            for (uint32_t c = 0; c < 4; ++c) image.row(y)[x * 4 + c] = pixelByte(rect.x + x, rect.y + y, frame, c);
    return image;
}

bool imageIs(const ImageRgba8& image, const PixelRect& rect, uint64_t frame)
{
    for (uint32_t y = 0; y < rect.height; ++y)
        for (uint32_t x = 0; x < rect.width; ++x)
            for (uint32_t c = 0; c < 4; ++c)
                if (image.row(y)[x * 4 + c] != pixelByte(rect.x + x, rect.y + y, frame, c)) return false;
    return true;
}

std::vector<PixelRect> partition(const PixelRect& screen, uint32_t parts, uint64_t seed)
{
    std::vector<PixelRect> out{screen};
    std::mt19937_64 rng(seed);
    while (out.size() < parts) {
        std::sort(out.begin(), out.end(), [](const PixelRect& a, const PixelRect& b) { return a.area() > b.area(); });
        PixelRect r = out.front();
        out.erase(out.begin());
        bool vertical = r.width >= r.height;
        if (rng() % 4 == 0) vertical = !vertical;
        if ((vertical ? r.width : r.height) < 2) vertical = !vertical;
        uint32_t extent = vertical ? r.width : r.height;
        uint32_t cut = 1 + uint32_t(rng() % (extent - 1));
        if (vertical) {
            out.push_back({r.x, r.y, cut, r.height});
            out.push_back({r.x + cut, r.y, r.width - cut, r.height});
        } else {
            out.push_back({r.x, r.y, r.width, cut});
            out.push_back({r.x, r.y + cut, r.width, r.height - cut});
        }
    }
    std::sort(out.begin(), out.end(), [](const PixelRect& a, const PixelRect& b) { return std::tie(a.x, a.y) < std::tie(b.x, b.y); });
    return out;
}

uint32_t ownerOf(const Membership& m, uint32_t tile) { return m.isLive(tile) ? tile : m.liveRank(0); }

PixelRect scenarioRegion(const TestWall& wall, const Membership& m, uint32_t rank, uint64_t f)
{
    return partition(wall.screen(), m.liveCount(), f * 1000 + m.epoch)[m.liveIndex(rank)];
}

ExchangeStats runScenarioFrame(Transport& t, const TestWall& wall, const Membership& m, uint32_t rank, uint64_t f)
{
    t.barrier(SyncPoint::Camera, f);
    PixelRect region = scenarioRegion(wall, m, rank, f);
    ImageRgba8 pixels = filledImage(region, f);
    t.barrier(SyncPoint::Render, f);

    std::vector<uint32_t> mine;
    std::vector<PixelRect> tiles;
    for (uint32_t tile = 0; tile < wall.workers(); ++tile)
        if (ownerOf(m, tile) == rank) {
            mine.push_back(tile);
            tiles.push_back(wall.tile(tile));
        }
    std::vector<ImageRgba8> images(mine.size(), ImageRgba8(wall.tile_width, wall.tile_height));
    std::vector<ImageRgba8*> pointers;
    for (ImageRgba8& i : images) pointers.push_back(&i);
    std::vector<uint64_t> covered(mine.size(), 0);
    std::vector<std::vector<PixelRect>> rects(wall.workers());
    for (uint32_t tile = 0; tile < wall.workers(); ++tile) {
        PixelRect piece = intersect(region, wall.tile(tile));
        if (piece.empty()) continue;
        uint32_t owner = ownerOf(m, tile);
        if (owner != rank) {
            rects[owner].push_back(piece);
            continue;
        }
        size_t i = size_t(std::find(mine.begin(), mine.end(), tile) - mine.begin());
        paste(images[i], crop(pixels, piece.x - region.x, piece.y - region.y, piece.width, piece.height), piece.x - tiles[i].x,
              piece.y - tiles[i].y);
        covered[i] += piece.area();
    }
    std::vector<PiecesTo> outgoing;
    for (uint32_t p = 0; p < wall.workers(); ++p)
        if (p != rank && m.isLive(p)) outgoing.push_back({p, rects[p]});
    ExchangeStats stats = t.exchange(f, outgoing, pixels, region, TileTargets{tiles, pointers, covered});
    for (size_t i = 0; i < mine.size(); ++i) {
        if (covered[i] != tiles[i].area() || !imageIs(images[i], tiles[i], f))
            throw std::runtime_error("frame " + std::to_string(f) + ": tile " + std::to_string(mine[i]) + " is wrong");
    }
    t.barrier(SyncPoint::Display, f);
    return stats;
}

}  // namespace tessera
