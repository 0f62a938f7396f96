#pragma once
// Window mode (--display x11): every tile a worker shows appears in a borderless window of
// its own on the tile's X display, at the tile's place (wall_layout.h windowOf), presented
// through a Vulkan swapchain (VK_KHR_xcb_surface). The worker stages each tile's pixels into
// its window's next image before the display barrier and presents all of them right after
// it: the display barrier is the wall's swap barrier.
//
// A tile whose display cannot be reached (a survivor covering for a worker on another X
// server) is not shown by this worker: its window stays dark. Windows are override-redirect,
// so no window manager moves or decorates them.

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "renderer.h"
#include "util/image.h"
#include "wall/wall_layout.h"

namespace tessera {

class TilePresenter {
public:
    // Needs a renderer created with RendererOptions::presentation.
    TilePresenter(Renderer& renderer, const WallLayout& wall, uint32_t rank);
    ~TilePresenter();
    TilePresenter(const TilePresenter&) = delete;
    TilePresenter& operator=(const TilePresenter&) = delete;

    // The tiles this worker shows from now on: windows open for new ones (when their display
    // can be reached) and close for the others.
    void show(std::span<const uint32_t> tiles);
    // Copies `pixels` (the tile's size) into the tile's next swapchain image.
    void stage(uint32_t tile, const ImageRgba8& pixels);
    // Presents every staged image.
    void present();
    // The tiles that have a window now.
    std::vector<uint32_t> windowed() const;

private:
    struct Window;
    Renderer& renderer_;
    WallLayout wall_;
    uint32_t rank_;
    std::vector<std::unique_ptr<Window>> windows_;
};

}  // namespace tessera
