#include "render_command.h"

#include <charconv>
#include <filesystem>
#include <memory>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "renderer.h"
#include "scene_options.h"
#include "util/error.h"
#include "util/image.h"
#include "util/parse.h"

namespace tessera {

namespace {

struct RenderOptions {
    SceneOptions scene;
    uint32_t width = 1920;
    uint32_t height = 1080;
    std::string camera;  // empty: the default three-quarter view
    std::string region;  // empty: the full screen
    std::string out = "tessera.png";
    uint32_t device = 0;
    bool validation = false;
};

// "X,Y,W,H" -> a pixel rectangle.
PixelRect parseRegion(const std::string& text)
{
    uint32_t v[4] = {0, 0, 0, 0};
    const char* p = text.data();
    const char* end = text.data() + text.size();
    for (int i = 0; i < 4; ++i) {
        auto [next, ec] = std::from_chars(p, end, v[i]);
        if (ec != std::errc() || (i < 3 && (next == end || *next != ',')) || (i == 3 && next != end))
            failInput("--region: expected X,Y,W,H in pixels, got '{}'", text);
        p = next + 1;
    }
    return {v[0], v[1], v[2], v[3]};
}

void runRender(const RenderOptions& options)
{
    PixelRect region = options.region.empty() ? PixelRect{0, 0, options.width, options.height} : parseRegion(options.region);
    if (region.empty() || uint64_t(region.x) + region.width > options.width || uint64_t(region.y) + region.height > options.height)
        failInput("--region {}: must be a non-empty rectangle inside the {}x{} screen", options.region, options.width, options.height);
    std::filesystem::path out(options.out);
    if (out.has_parent_path() && !std::filesystem::is_directory(out.parent_path()))
        failInput("--out {}: directory {} does not exist", options.out, out.parent_path().string());

    Scene scene = loadSceneFromOptions(options.scene);
    SceneView view = scene.view();
    float aspect = float(options.width) / float(options.height);
    Camera camera = options.camera.empty() ? defaultCamera(view.bounds, aspect) : parseCamera(options.camera, view.bounds);

    Renderer renderer(RendererOptions{options.device, options.validation});
    spdlog::info("uploading geometry to {}", renderer.deviceName());
    renderer.setScene(view);
    spdlog::info("rendering {}x{} region of a {}x{} frame", region.width, region.height, options.width, options.height);
    ImageRgba8 image = renderer.render(camera, options.width, options.height, region);
    writePng(out, image);

    const RenderStats& stats = renderer.lastStats();
    fmt::print("rendered {} triangles ({} objects) of {} in {:.1f} ms ({:.1f} ms on the device, {:.2f} M triangles/s)\n",
               stats.triangles_drawn, stats.objects_drawn, scene.name, stats.frame_ms, stats.gpu_ms,
               double(stats.triangles_drawn) / (stats.gpu_ms * 1e3));
    fmt::print("wrote {}\n", std::filesystem::absolute(out).string());
    if (renderer.validationMessages() > 0)
        throw std::runtime_error(fmt::format("{} Vulkan validation message(s) reported", renderer.validationMessages()));
}

}  // namespace

void addRenderCommand(CLI::App& app)
{
    auto options = std::make_shared<RenderOptions>();
    CLI::App* command = app.add_subcommand("render", "Render one frame of a scene to a PNG");
    command->add_option("--scene", options->scene.spec, "plant, plant:SIZE[:SEED] or a .gltf/.glb/.ply file (default: plant)");
    addReplicateOption(*command, options->scene);
    command->add_option("--width", options->width, "Screen width in pixels")->check(CLI::Range(1u, 32768u));
    command->add_option("--height", options->height, "Screen height in pixels")->check(CLI::Range(1u, 32768u));
    command->add_option("--camera", options->camera, "EX,EY,EZ,TX,TY,TZ[,FOV] (default: a view of the whole scene)");
    command->add_option("--region", options->region, "Render only X,Y,W,H of the screen (default: all of it)");
    command->add_option("--out", options->out, "PNG file to write")->capture_default_str();
    command->add_option("--device", options->device, "Vulkan device index")->capture_default_str();
    command->add_flag("--validation", options->validation, "Enable the Khronos validation layer; any message fails the run");
    command->callback([options] { runRender(*options); });
}

}  // namespace tessera
