#include "tile_presenter.h"

#include <xcb/xcb.h>

#include <algorithm>
#include <cstring>

#include <vulkan/vulkan.h>
#include <vulkan/vulkan_xcb.h>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "device.h"
#include "resources.h"
#include "util/error.h"
#include "vk_check.h"

namespace tessera {

namespace {

constexpr uint64_t kAcquireTimeoutNs = 5'000'000'000ull;

// The one format the tile's bytes go into unchanged, or with red and blue swapped.
struct ChosenFormat {
    VkSurfaceFormatKHR format{};
    bool swap_red_blue = false;
};

ChosenFormat chooseFormat(const std::vector<VkSurfaceFormatKHR>& formats)
{
    for (VkFormat want : {VK_FORMAT_B8G8R8A8_UNORM, VK_FORMAT_R8G8B8A8_UNORM, VK_FORMAT_B8G8R8A8_SRGB, VK_FORMAT_R8G8B8A8_SRGB})
        for (const VkSurfaceFormatKHR& f : formats)
            if (f.format == want)
                return {f, want == VK_FORMAT_B8G8R8A8_UNORM || want == VK_FORMAT_B8G8R8A8_SRGB};
    failDevice("--display x11: the window system offers no 8-bit RGBA or BGRA swapchain format");
}

}  // namespace

struct TilePresenter::Window {
    Device& device;
    uint32_t tile = 0;
    xcb_connection_t* connection = nullptr;
    xcb_window_t window = 0;
    VkSurfaceKHR surface = VK_NULL_HANDLE;
    VkSwapchainKHR swapchain = VK_NULL_HANDLE;
    std::vector<VkImage> images;
    std::vector<VkSemaphore> ready_to_present;  // one per swapchain image
    VkSemaphore acquired = VK_NULL_HANDLE;
    CommandContext commands;
    Buffer staging;
    ChosenFormat format;
    VkExtent2D extent{};
    uint32_t image_index = 0;
    bool staged = false;
    bool in_flight = false;  // `commands` was submitted and not yet waited for

    explicit Window(Device& d) : device(d) {}
    Window(const Window&) = delete;
    Window& operator=(const Window&) = delete;

    ~Window()
    {
        if (device.device) vkQueueWaitIdle(device.queue);
        destroySwapchain();
        destroyBuffer(staging, device);
        destroyCommandContext(commands, device);
        if (acquired) vkDestroySemaphore(device.device, acquired, nullptr);
        if (surface) vkDestroySurfaceKHR(device.instance, surface, nullptr);
        if (connection) {
            if (window) xcb_destroy_window(connection, window);
            xcb_flush(connection);
            xcb_disconnect(connection);
        }
    }

    void destroySwapchain()
    {
        for (VkSemaphore s : ready_to_present) vkDestroySemaphore(device.device, s, nullptr);
        ready_to_present.clear();
        if (swapchain) vkDestroySwapchainKHR(device.device, swapchain, nullptr);
        swapchain = VK_NULL_HANDLE;
        images.clear();
    }

    // False when the display cannot be reached.
    bool open(const TileWindow& place, uint32_t width, uint32_t height)
    {
        int screen_number = 0;
        connection = xcb_connect(place.display.empty() ? nullptr : place.display.c_str(), &screen_number);
        if (xcb_connection_has_error(connection)) {
            xcb_disconnect(connection);
            connection = nullptr;
            return false;
        }
        xcb_screen_iterator_t it = xcb_setup_roots_iterator(xcb_get_setup(connection));
        for (int i = 0; i < screen_number && it.rem > 0; ++i) xcb_screen_next(&it);
        if (it.rem == 0) return false;
        xcb_screen_t* screen = it.data;
        window = xcb_generate_id(connection);
        // Override-redirect: no window manager frames or moves it. No background: until the
        // first image arrives, whatever was there stays (a survivor's window for the same tile).
        uint32_t mask = XCB_CW_BACK_PIXMAP | XCB_CW_OVERRIDE_REDIRECT;
        uint32_t values[] = {XCB_BACK_PIXMAP_NONE, 1};
        xcb_create_window(connection, XCB_COPY_FROM_PARENT, window, screen->root, int16_t(place.x), int16_t(place.y),
                          uint16_t(width), uint16_t(height), 0, XCB_WINDOW_CLASS_INPUT_OUTPUT, screen->root_visual, mask, values);
        std::string title = fmt::format("tessera tile {}", tile);
        xcb_change_property(connection, XCB_PROP_MODE_REPLACE, window, XCB_ATOM_WM_NAME, XCB_ATOM_STRING, 8,
                            uint32_t(title.size()), title.c_str());
        xcb_map_window(connection, window);
        xcb_flush(connection);

        VkXcbSurfaceCreateInfoKHR info{VK_STRUCTURE_TYPE_XCB_SURFACE_CREATE_INFO_KHR};
        info.connection = connection;
        info.window = window;
        VK_CHECK(vkCreateXcbSurfaceKHR(device.instance, &info, nullptr, &surface));
        VkBool32 supported = VK_FALSE;
        VK_CHECK(vkGetPhysicalDeviceSurfaceSupportKHR(device.physical, device.queue_family, surface, &supported));
        if (!supported) failDevice("--display x11: '{}' cannot present to display '{}'", device.properties.deviceName, place.display);

        VkSemaphoreCreateInfo semaphore{VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
        VK_CHECK(vkCreateSemaphore(device.device, &semaphore, nullptr, &acquired));
        nameObject(device, VK_OBJECT_TYPE_SEMAPHORE, acquired, fmt::format("tile {} image acquired", tile));
        createCommandContext(commands, device, fmt::format("tile {} present commands", tile));
        createBuffer(staging, device, VkDeviceSize(width) * height * 4, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, MemoryUse::Upload,
                     fmt::format("tile {} present staging", tile));
        extent = {width, height};
        createSwapchain();
        return true;
    }

    void createSwapchain()
    {
        VkSurfaceCapabilitiesKHR caps{};
        VK_CHECK(vkGetPhysicalDeviceSurfaceCapabilitiesKHR(device.physical, surface, &caps));
        if (!(caps.supportedUsageFlags & VK_IMAGE_USAGE_TRANSFER_DST_BIT))
            failDevice("--display x11: swapchain images of '{}' cannot be copied into", device.properties.deviceName);
        uint32_t count = 0;
        VK_CHECK(vkGetPhysicalDeviceSurfaceFormatsKHR(device.physical, surface, &count, nullptr));
        std::vector<VkSurfaceFormatKHR> formats(count);
        VK_CHECK_ALLOW(vkGetPhysicalDeviceSurfaceFormatsKHR(device.physical, surface, &count, formats.data()), VK_INCOMPLETE);
        format = chooseFormat(formats);
        VkSwapchainCreateInfoKHR info{VK_STRUCTURE_TYPE_SWAPCHAIN_CREATE_INFO_KHR};
        info.surface = surface;
        info.minImageCount = std::max(2u, caps.minImageCount);
        if (caps.maxImageCount != 0) info.minImageCount = std::min(info.minImageCount, caps.maxImageCount);
        info.imageFormat = format.format.format;
        info.imageColorSpace = format.format.colorSpace;
        // The window's size, unless the surface insists on its own.
        info.imageExtent = caps.currentExtent.width == UINT32_MAX ? extent : caps.currentExtent;
        info.imageArrayLayers = 1;
        info.imageUsage = VK_IMAGE_USAGE_TRANSFER_DST_BIT;
        info.imageSharingMode = VK_SHARING_MODE_EXCLUSIVE;
        info.preTransform = caps.currentTransform;
        info.compositeAlpha = (caps.supportedCompositeAlpha & VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR)
                                  ? VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR
                                  : VkCompositeAlphaFlagBitsKHR(caps.supportedCompositeAlpha & -caps.supportedCompositeAlpha);
        info.presentMode = VK_PRESENT_MODE_FIFO_KHR;  // always there, and what a wall wants: whole frames at vblank
        info.clipped = VK_TRUE;
        info.oldSwapchain = swapchain;
        VkSwapchainKHR created = VK_NULL_HANDLE;
        VK_CHECK(vkCreateSwapchainKHR(device.device, &info, nullptr, &created));
        destroySwapchain();
        swapchain = created;
        nameObject(device, VK_OBJECT_TYPE_SWAPCHAIN_KHR, swapchain, fmt::format("tile {} swapchain", tile));
        if (info.imageExtent.width != extent.width || info.imageExtent.height != extent.height)
            failInput("--display x11: tile {}'s window is {}x{}, its tile {}x{}", tile, info.imageExtent.width,
                      info.imageExtent.height, extent.width, extent.height);
        VK_CHECK(vkGetSwapchainImagesKHR(device.device, swapchain, &count, nullptr));
        images.resize(count);
        VK_CHECK_ALLOW(vkGetSwapchainImagesKHR(device.device, swapchain, &count, images.data()), VK_INCOMPLETE);
        VkSemaphoreCreateInfo semaphore{VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
        ready_to_present.resize(count);
        for (uint32_t i = 0; i < count; ++i) {
            VK_CHECK(vkCreateSemaphore(device.device, &semaphore, nullptr, &ready_to_present[i]));
            nameObject(device, VK_OBJECT_TYPE_SEMAPHORE, ready_to_present[i], fmt::format("tile {} image {} ready", tile, i));
        }
    }

    void stage(const ImageRgba8& pixels)
    {
        if (in_flight) {
            waitForCommands(device, commands);
            in_flight = false;
        }
        VkResult acquire = vkAcquireNextImageKHR(device.device, swapchain, kAcquireTimeoutNs, acquired, VK_NULL_HANDLE, &image_index);
        if (acquire == VK_ERROR_OUT_OF_DATE_KHR) {
            VK_CHECK(vkDeviceWaitIdle(device.device));
            createSwapchain();
            acquire = vkAcquireNextImageKHR(device.device, swapchain, kAcquireTimeoutNs, acquired, VK_NULL_HANDLE, &image_index);
        }
        VK_CHECK_ALLOW(acquire, VK_SUBOPTIMAL_KHR);

        auto* out = static_cast<uint8_t*>(staging.data);
        if (format.swap_red_blue) {
            for (size_t p = 0; p < pixels.pixels.size(); p += 4) {
                out[p] = pixels.pixels[p + 2];
                out[p + 1] = pixels.pixels[p + 1];
                out[p + 2] = pixels.pixels[p];
                out[p + 3] = 255;
            }
        } else {
            std::memcpy(out, pixels.pixels.data(), pixels.pixels.size());
        }

        VkCommandBuffer cmd = beginCommands(device, commands);
        VkImageMemoryBarrier2 to_copy{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER_2};
        to_copy.srcStageMask = VK_PIPELINE_STAGE_2_COPY_BIT;
        to_copy.dstStageMask = VK_PIPELINE_STAGE_2_COPY_BIT;
        to_copy.dstAccessMask = VK_ACCESS_2_TRANSFER_WRITE_BIT;
        to_copy.oldLayout = VK_IMAGE_LAYOUT_UNDEFINED;
        to_copy.newLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
        to_copy.image = images[image_index];
        to_copy.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
        VkDependencyInfo dependency{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
        dependency.imageMemoryBarrierCount = 1;
        dependency.pImageMemoryBarriers = &to_copy;
        vkCmdPipelineBarrier2(cmd, &dependency);
        VkBufferImageCopy copy{};
        copy.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
        copy.imageExtent = {extent.width, extent.height, 1};
        vkCmdCopyBufferToImage(cmd, staging.buffer, images[image_index], VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &copy);
        VkImageMemoryBarrier2 to_present = to_copy;
        to_present.srcStageMask = VK_PIPELINE_STAGE_2_COPY_BIT;
        to_present.srcAccessMask = VK_ACCESS_2_TRANSFER_WRITE_BIT;
        to_present.dstStageMask = VK_PIPELINE_STAGE_2_NONE;
        to_present.dstAccessMask = VK_ACCESS_2_NONE;
        to_present.oldLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
        to_present.newLayout = VK_IMAGE_LAYOUT_PRESENT_SRC_KHR;
        dependency.pImageMemoryBarriers = &to_present;
        vkCmdPipelineBarrier2(cmd, &dependency);
        VK_CHECK(vkEndCommandBuffer(cmd));

        VkSemaphoreSubmitInfo wait{VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO};
        wait.semaphore = acquired;
        wait.stageMask = VK_PIPELINE_STAGE_2_COPY_BIT;
        VkSemaphoreSubmitInfo signal{VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO};
        signal.semaphore = ready_to_present[image_index];
        signal.stageMask = VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT;
        VkCommandBufferSubmitInfo command{VK_STRUCTURE_TYPE_COMMAND_BUFFER_SUBMIT_INFO};
        command.commandBuffer = cmd;
        VkSubmitInfo2 submit{VK_STRUCTURE_TYPE_SUBMIT_INFO_2};
        submit.waitSemaphoreInfoCount = 1;
        submit.pWaitSemaphoreInfos = &wait;
        submit.commandBufferInfoCount = 1;
        submit.pCommandBufferInfos = &command;
        submit.signalSemaphoreInfoCount = 1;
        submit.pSignalSemaphoreInfos = &signal;
        VK_CHECK(vkQueueSubmit2(device.queue, 1, &submit, commands.fence));
        in_flight = true;
        staged = true;
    }

    void present()
    {
        if (!staged) return;
        staged = false;
        VkPresentInfoKHR info{VK_STRUCTURE_TYPE_PRESENT_INFO_KHR};
        info.waitSemaphoreCount = 1;
        info.pWaitSemaphores = &ready_to_present[image_index];
        info.swapchainCount = 1;
        info.pSwapchains = &swapchain;
        info.pImageIndices = &image_index;
        VkResult r = vkQueuePresentKHR(device.queue, &info);
        if (r == VK_ERROR_OUT_OF_DATE_KHR || r == VK_SUBOPTIMAL_KHR) {
            waitForCommands(device, commands);
            in_flight = false;
            VK_CHECK(vkDeviceWaitIdle(device.device));
            createSwapchain();
            return;
        }
        VK_CHECK(r);
        xcb_flush(connection);
    }
};

TilePresenter::TilePresenter(Renderer& renderer, const WallLayout& wall, uint32_t rank) : renderer_(renderer), wall_(wall), rank_(rank)
{
    if (!renderer.device().presentation) throw std::logic_error("TilePresenter: the renderer's device cannot present");
}

TilePresenter::~TilePresenter() = default;

void TilePresenter::show(std::span<const uint32_t> tiles)
{
    std::erase_if(windows_, [&](const std::unique_ptr<Window>& w) { return std::find(tiles.begin(), tiles.end(), w->tile) == tiles.end(); });
    for (uint32_t t : tiles) {
        if (std::any_of(windows_.begin(), windows_.end(), [&](const auto& w) { return w->tile == t; })) continue;
        auto window = std::make_unique<Window>(renderer_.device());
        window->tile = t;
        TileWindow place = wall_.windowOf(t);
        if (!window->open(place, wall_.tile_width, wall_.tile_height)) {
            // Its own tile must be shown; a tile taken over on an unreachable display stays dark.
            if (t == rank_) failInput("--display x11: worker {} cannot open display '{}'", rank_, place.display);
            spdlog::warn("tile {}: display '{}' cannot be reached from worker {}; its window stays dark", t, place.display, rank_);
            continue;
        }
        spdlog::info("tile {}: window {}x{} at {},{} on display '{}'", t, wall_.tile_width, wall_.tile_height, place.x, place.y,
                     place.display.empty() ? "$DISPLAY" : place.display);
        windows_.push_back(std::move(window));
    }
}

void TilePresenter::stage(uint32_t tile, const ImageRgba8& pixels)
{
    for (auto& w : windows_)
        if (w->tile == tile) w->stage(pixels);
}

void TilePresenter::present()
{
    for (auto& w : windows_) w->present();
}

std::vector<uint32_t> TilePresenter::windowed() const
{
    std::vector<uint32_t> tiles;
    for (const auto& w : windows_) tiles.push_back(w->tile);
    return tiles;
}

}  // namespace tessera
