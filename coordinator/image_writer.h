#pragma once
// The wall's images, written off the frame loop: a thread of their own encodes and writes them.

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "util/image.h"
#include "wall/wall_layout.h"

namespace tessera {

// Saved images are encoded and written on a thread of their own, off the frame loop.
class ImageWriter {
public:
    ImageWriter();
    ~ImageWriter() { finish(); }

    // Queues a file; waits while two are already queued (big walls make big images).
    void write(std::filesystem::path file, ImageRgba8 image);
    // Writes what is queued; throws InputError if a file could not be written.
    void finish();

private:
    struct Job {
        std::filesystem::path file;
        ImageRgba8 image;
    };
    void loop();

    std::mutex mutex_;
    std::condition_variable ready_, room_;
    std::deque<Job> queue_;
    bool done_ = false;
    std::string error_;
    std::thread thread_;
};

// Frame f of the wall as shown: each tile's pixels (tile_height rows of tile_width RGBA pixels
// from tile_pixels(t)) queued as DIR/tile-T-FFFF.png, and the wall, bezels black, as
// DIR/wall-FFFF.png; returns the wall's file.
std::string saveWallFrame(ImageWriter& writer, const WallLayout& layout, const std::string& dir, uint64_t frame,
                          const std::function<const uint8_t*(uint32_t)>& tile_pixels);

}  // namespace tessera
