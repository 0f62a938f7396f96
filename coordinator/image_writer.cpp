#include "image_writer.h"

#include <cstring>

#include <fmt/format.h>

#include "interrupt_signals.h"
#include "util/error.h"

namespace tessera {

ImageWriter::ImageWriter()
{
    withInterruptSignalsBlocked([this] { thread_ = std::thread([this] { loop(); }); });
}

void ImageWriter::write(std::filesystem::path file, ImageRgba8 image)
{
    std::unique_lock lock(mutex_);
    room_.wait(lock, [&] { return queue_.size() < 2 || !error_.empty(); });
    if (!error_.empty()) failInput("{}", error_);
    queue_.push_back({std::move(file), std::move(image)});
    ready_.notify_one();
}
void ImageWriter::finish()
{
    {
        std::lock_guard lock(mutex_);
        done_ = true;
        ready_.notify_one();
    }
    if (thread_.joinable()) thread_.join();
    if (!error_.empty()) {
        std::string error = std::move(error_);
        error_.clear();
        throw InputError(error);
    }
}

void ImageWriter::loop()
{
    for (;;) {
        Job job;
        {
            std::unique_lock lock(mutex_);
            ready_.wait(lock, [&] { return !queue_.empty() || done_; });
            if (queue_.empty()) return;
            job = std::move(queue_.front());
            queue_.pop_front();
            room_.notify_one();
        }
        try {
            writePng(job.file, job.image);
        } catch (const std::exception& e) {
            std::lock_guard lock(mutex_);
            if (error_.empty()) error_ = e.what();
            room_.notify_one();
        }
    }
}

std::string saveWallFrame(ImageWriter& writer, const WallLayout& layout, const std::string& dir, uint64_t frame,
                          const std::function<const uint8_t*(uint32_t)>& tile_pixels)
{
    ImageRgba8 wall(layout.screenWidth(), layout.screenHeight());
    for (size_t p = 3; p < wall.pixels.size(); p += 4) wall.pixels[p] = 255;
    const size_t row_bytes = size_t(layout.tile_width) * 4;
    const std::filesystem::path out(dir);
    for (uint32_t t = 0; t < layout.tiles(); ++t) {
        const PixelRect place = layout.tile(t);
        const uint8_t* buffer = tile_pixels(t);
        ImageRgba8 tile(layout.tile_width, layout.tile_height);
        std::memcpy(tile.pixels.data(), buffer, tile.pixels.size());
        for (uint32_t y = 0; y < layout.tile_height; ++y)
            std::memcpy(wall.row(place.y + y) + size_t(place.x) * 4, buffer + y * row_bytes, row_bytes);
        writer.write(out / fmt::format("tile-{}-{:04}.png", t, frame), std::move(tile));
    }
    std::filesystem::path file = out / fmt::format("wall-{:04}.png", frame);
    writer.write(file, std::move(wall));
    return file.string();
}

}  // namespace tessera
