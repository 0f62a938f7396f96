#include "wall/stats_overlay.h"

#include <algorithm>
#include <array>

#include <fmt/format.h>

#include "util/bitmap_font.h"

namespace tessera {

namespace {

constexpr uint32_t kWhite = 0xffffff, kGrey = 0xb0b0b0, kBackground = 0x101010;

struct StepBar {
    const char* label;
    double ms;
    uint32_t color;  // RGB, R in the low byte
};

std::array<StepBar, 8> barsOf(const WorkerFrameStats& s)
{
    const double raster = std::max(0.0, s.render_ms - s.cull_ms - s.upload_ms - s.reform_ms);
    return {{
        {"LOD", s.lod_ms, 0x40c0ff},
        {"BALANCE", s.balance_ms, 0xff80c0},
        {"OUT-OF-CORE", s.cull_ms + s.upload_ms, 0x40a0ff},
        {"REFORM", s.reform_ms, 0xffc040},
        {"RASTER", raster, 0x40ff60},
        {"EXCHANGE", s.exchange_ms, 0xff60ff},
        {"SYNC", s.camera_sync_ms + s.render_sync_ms + s.display_sync_ms, 0x4040ff},
        {"DISPLAY", s.display_ms, 0xffff40},
    }};
}

}  // namespace

void drawStatsOverlay(ImageRgba8& tile, uint32_t worker, std::string_view device, const WorkerFrameStats& current,
                      const WorkerFrameStats* last)
{
    const uint32_t scale = tile.width >= 640 && tile.height >= 360 ? 2 : 1;
    const int32_t line = int32_t((kGlyphRows + 4) * scale), margin = int32_t(4 * scale);
    const int32_t label_width = int32_t(12 * kGlyphAdvance * scale), bar_width = int32_t(100 * scale);
    const std::array<std::string, 2> header = {
        fmt::format("WORKER {}  {}", worker, device),
        fmt::format("FRAME {}  {:.2f} M TRIANGLES  {} OBJECTS  REGION {}X{}", current.frame, double(current.triangles_submitted) / 1e6,
                    current.objects_submitted, current.region.width, current.region.height),
    };
    size_t widest = 0;
    for (const std::string& h : header) widest = std::max(widest, h.size());
    const auto bars = barsOf(last ? *last : current);
    const int32_t rows = int32_t(header.size() + (last ? bars.size() + 1 : 0));
    const int32_t width = std::max(int32_t(widest * kGlyphAdvance * scale), label_width + bar_width + int32_t(10 * kGlyphAdvance * scale));
    fillRect(tile, 0, 0, width + 2 * margin, rows * line + 2 * margin, kBackground, 190);

    int32_t y = margin;
    for (const std::string& h : header) {
        drawText(tile, margin, y, h, scale, kWhite);
        y += line;
    }
    if (!last) return;
    double frame_ms = 0.0;
    for (const StepBar& b : bars) frame_ms += b.ms;
    drawText(tile, margin, y, fmt::format("FRAME {}: {:.1f} MS", last->frame, frame_ms), scale, kGrey);
    y += line;
    for (const StepBar& b : bars) {
        drawText(tile, margin, y, b.label, scale, kGrey);
        const int32_t length = frame_ms > 0.0 ? int32_t(double(bar_width) * b.ms / frame_ms + 0.5) : 0;
        fillRect(tile, margin + label_width, y, std::max(length, 1), int32_t(kGlyphRows * scale), b.color, 255);
        drawText(tile, margin + label_width + bar_width + int32_t(kGlyphAdvance * scale), y, fmt::format("{:.1f}", b.ms), scale, kWhite);
        y += line;
    }
}

}  // namespace tessera
