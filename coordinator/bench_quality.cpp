#include "bench_quality.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <memory>
#include <thread>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "lod/lod_selection.h"
#include "render_worker.h"
#include "scene/camera_path.h"
#include "scene_options.h"
#include "util/error.h"
#include "util/parse.h"
#include "util/time.h"

namespace tessera {

namespace {

struct BenchQualityOptions {
    SceneOptions scene;
    std::vector<std::string> budgets{"10%", "2M"};
    std::string screen = "1920x1080";
    uint32_t frames = 12;
    double max_error = 0.0;
    uint32_t supersample = 1;  // samples a pixel along each axis; 1: the raw, aliased render
    std::string pictures;  // directory for the worst frames side by side; empty: none
    bool shifted_reference = false;  // also score full detail sampled a quarter of a sample off
};

// "10%" of the scene's triangles, or a budget as --budget takes it.
uint64_t budgetOf(const std::string& text, uint64_t scene_triangles)
{
    if (!text.empty() && text.back() == '%') {
        std::string number = text.substr(0, text.size() - 1);
        char* end = nullptr;
        double percent = number.empty() ? 0.0 : std::strtod(number.c_str(), &end);
        if (number.empty() || end != number.c_str() + number.size()) failInput("--budgets {}: expected a share such as 10%", text);
        if (!(percent > 0.0 && percent <= 100.0)) failInput("--budgets {}: a share must be in (0, 100]%", text);
        return std::max<uint64_t>(1, uint64_t(double(scene_triangles) * percent / 100.0));
    }
    return parseTriangleBudget(text, "--budgets");
}

struct BudgetRow {
    uint64_t budget = 0;
    double triangles = 0.0, psnr_mean = 0.0, ssim_mean = 0.0, error_max_mean = 0.0, select_ms = 0.0;
    double psnr_worst = std::numeric_limits<double>::infinity(), ssim_worst = 2.0;
    uint64_t worst_frame = 0;
    ImageRgba8 worst_full, worst_lod;
};

// The selection, made for the screen, with its footprints on a canvas `factor` times larger
// along each axis and a pixel wider on every side, so that rounding never culls an object
// from a block it covers (a block it does not cover draws nothing of it).
LodSelection onLargerCanvas(const LodSelection& lod, uint32_t factor, uint32_t w, uint32_t h)
{
    LodSelection larger = lod;
    float fw = float(w * factor), fh = float(h * factor), k = float(factor);
    for (ObjectFootprint& f : larger.footprints) {
        f.x0 = std::max(0.0f, f.x0 * k - 1.0f);
        f.y0 = std::max(0.0f, f.y0 * k - 1.0f);
        f.x1 = std::min(fw, f.x1 * k + 1.0f);
        f.y1 = std::min(fh, f.y1 * k + 1.0f);
    }
    return larger;
}

// The frame as the screen shows it: rendered at `factor` x `factor` samples a pixel and box-
// filtered when factor > 1.
ImageRgba8 renderAtScreen(RenderWorker& worker, const Camera& camera, uint32_t w, uint32_t h, const LodSelection& lod,
                          uint32_t factor)
{
    if (factor == 1) return worker.render(camera, w, h, &lod).image;
    LodSelection larger = onLargerCanvas(lod, factor, w, h);
    return boxDownsample(worker.render(camera, w * factor, h * factor, &larger).image, factor);
}

// Full detail as the screen shows it, every sample a quarter of a sample up and left of the
// reference's: a displacement no viewer sees, which on geometry finer than a pixel moves the
// aliasing as much as a change of the geometry would. What it scores is the floor of what the
// measure can tell apart, for a picture that does not repeat the reference's samples exactly.
ImageRgba8 shiftedByAQuarterSample(RenderWorker& worker, const Camera& camera, uint32_t w, uint32_t h, const LodSelection& lod,
                                   uint32_t factor)
{
    const uint32_t k = 2 * factor;
    LodSelection larger = onLargerCanvas(lod, k, w, h);
    ImageRgba8 twice = firstSamples(worker.render(camera, w * k, h * k, &larger).image, 2);
    return factor == 1 ? twice : boxDownsample(twice, factor);
}

// Scores `image` against `reference` into `row`, keeping the worst frame's pictures if asked.
void score(BudgetRow& row, const ImageRgba8& image, const ImageRgba8& reference, uint64_t frame, uint32_t frames,
           bool keep_pictures)
{
    double p = std::min(psnr(image, reference), 99.0);  // identical images: 99 dB, not infinity
    double s = ssim(image, reference);
    row.psnr_mean += p / frames;
    row.ssim_mean += s / frames;
    row.ssim_worst = std::min(row.ssim_worst, s);
    if (p < row.psnr_worst) {
        row.psnr_worst = p;
        row.worst_frame = frame;
        if (keep_pictures) {
            row.worst_full = reference;
            row.worst_lod = image;
        }
    }
}

ImageRgba8 sideBySide(const ImageRgba8& left, const ImageRgba8& right)
{
    ImageRgba8 out(left.width + right.width, std::max(left.height, right.height));
    paste(out, left, 0, 0);
    paste(out, right, left.width, 0);
    return out;
}

void benchQuality(const BenchQualityOptions& options)
{
    auto [w, h] = parseExtent(options.screen, "--screen");
    if (w < 16 || h < 16 || w > 16384 || h > 16384) failInput("--screen {}x{}: 16 to 16384 pixels a side", w, h);
    if (options.frames == 0 || options.frames > 10000) failInput("--frames {}: 1 to 10000", options.frames);
    if (!(options.max_error >= 0.0 && options.max_error <= 1e6)) failInput("--max-error {}: 0 to 1000000 pixels", options.max_error);
    if (options.supersample == 0 || options.supersample > 4) failInput("--supersample {}: 1 to 4", options.supersample);
    const uint64_t largest = uint64_t(options.supersample) * (options.shifted_reference ? 2 : 1);
    if (uint64_t(w) * largest > 16384 || uint64_t(h) * largest > 16384)
        failInput("--supersample {}{}: a {}x{} screen rendered at {}x{} is over 16384 pixels a side", options.supersample,
                  options.shifted_reference ? " with --shifted-reference" : "", w, h, uint64_t(w) * largest, uint64_t(h) * largest);
    for (const std::string& b : options.budgets) budgetOf(b, 100);  // checked before the scene loads
    if (!options.pictures.empty()) {
        std::error_code ec;
        std::filesystem::create_directories(options.pictures, ec);
        if (!std::filesystem::is_directory(options.pictures, ec)) failInput("--pictures {}: cannot create the directory", options.pictures);
    }

    Scene scene = loadSceneFromOptions(options.scene);
    SceneView view = scene.view();
    if (!view.hasLod()) failInput("bench quality: {} has no LOD data", scene.name);
    SceneStats stats = computeStats(view);
    std::vector<BudgetRow> rows;
    for (const std::string& b : options.budgets) rows.push_back({budgetOf(b, stats.triangles)});
    BudgetRow shifted;  // full detail a quarter of a sample off (--shifted-reference)

    CameraPath path = walkthroughPath(view, float(w) / float(h));
    RenderWorker worker(view, scene.name, {uint32_t(w * largest), uint32_t(h * largest)});
    ThreadPool pool(std::max(1u, std::thread::hardware_concurrency()));
    LodSelection lod;
    for (uint32_t q = 0; q < options.frames; ++q) {
        uint64_t frame = options.frames == 1 ? 0 : uint64_t(q) * (path.frames.size() - 1) / (options.frames - 1);
        const Camera& camera = path.at(frame);
        selectLod(view, camera, w, h, kFullDetail, pool, lod);
        spdlog::info("frame {} ({}/{}): full detail, {:.1f} M triangles", frame, q + 1, options.frames,
                     double(lod.selected_triangles) / 1e6);
        ImageRgba8 reference = renderAtScreen(worker, camera, w, h, lod, options.supersample);
        if (options.shifted_reference) {
            shifted.triangles += double(lod.selected_triangles) / options.frames;
            score(shifted, shiftedByAQuarterSample(worker, camera, w, h, lod, options.supersample), reference, frame,
                  options.frames, !options.pictures.empty());
        }
        for (BudgetRow& row : rows) {
            auto start = SteadyClock::now();
            selectLod(view, camera, w, h, row.budget, pool, lod, options.max_error);
            row.select_ms += msSince(start) / options.frames;
            ImageRgba8 image = renderAtScreen(worker, camera, w, h, lod, options.supersample);
            row.triangles += double(lod.selected_triangles) / options.frames;
            row.error_max_mean += lod.max_error_pixels / options.frames;
            score(row, image, reference, frame, options.frames, !options.pictures.empty());
        }
    }

    fmt::print("{}: {} triangles; {}x{} screen, {} frames evenly spread over the {}-frame walkthrough{}{}\n\n", scene.name,
               stats.triangles, w, h, options.frames, path.frames.size(),
               options.max_error > 0.0 ? fmt::format(", --max-error {}", options.max_error) : std::string(),
               options.supersample > 1 ? fmt::format(", both images rendered at {0}x{0} samples a pixel and box-filtered",
                                                     options.supersample)
                                       : std::string());
    fmt::print("| N | M triangles drawn | PSNR dB mean | PSNR dB worst (frame) | SSIM mean | SSIM worst | largest projected error px (mean) | selection ms |\n");
    fmt::print("|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    auto write_worst = [&](const BudgetRow& row, const std::string& name, const std::string& what) {
        if (options.pictures.empty()) return;
        std::filesystem::path file = std::filesystem::path(options.pictures) / fmt::format("quality-{}-frame{}.png", name, row.worst_frame);
        writePng(file, sideBySide(row.worst_full, row.worst_lod));
        spdlog::info("wrote {} (full detail left, {} right)", file.string(), what);
    };
    for (const BudgetRow& row : rows) {
        fmt::print("| {:.2f}M | {:.2f} | {:.2f} | {:.2f} ({}) | {:.4f} | {:.4f} | {:.2f} | {:.1f} |\n", double(row.budget) / 1e6,
                   row.triangles / 1e6, row.psnr_mean, row.psnr_worst, row.worst_frame, row.ssim_mean, row.ssim_worst,
                   row.error_max_mean, row.select_ms);
        write_worst(row, std::to_string(row.budget), fmt::format("N = {}", row.budget));
    }
    if (options.shifted_reference) {
        fmt::print("| full detail, 1/4 sample off | {:.2f} | {:.2f} | {:.2f} ({}) | {:.4f} | {:.4f} | 0 | - |\n",
                   shifted.triangles / 1e6, shifted.psnr_mean, shifted.psnr_worst, shifted.worst_frame, shifted.ssim_mean,
                   shifted.ssim_worst);
        write_worst(shifted, "shifted", "full detail a quarter of a sample off");
    }
}

}  // namespace

void addBenchQualityCommand(CLI::App& bench)
{
    auto options = std::make_shared<BenchQualityOptions>();
    CLI::App* quality = bench.add_subcommand("quality", "Image quality (PSNR, SSIM) of LOD selection against full detail along the walkthrough");
    quality->add_option("--scene", options->scene.spec, "Scene spec, file or cache")->capture_default_str();
    addReplicateOption(*quality, options->scene);
    addCacheOptions(*quality, options->scene);
    quality->add_option("--budgets", options->budgets, "Triangle budgets N: counts (2M) or shares of the scene (10%)")
        ->delimiter(',')->capture_default_str();
    quality->add_option("--screen", options->screen, "WxH of the screen")->capture_default_str();
    quality->add_option("--frames", options->frames, "Frames compared, evenly spread over the walkthrough")->capture_default_str();
    quality->add_option("--max-error", options->max_error, "Projected error limit in pixels for the selection (0: off)")
        ->capture_default_str();
    quality->add_option("--supersample", options->supersample,
                        "Render both images at KxK samples a pixel and box-filter them to the screen before comparing (1-4; 1: aliased)")
        ->capture_default_str();
    quality->add_flag("--shifted-reference", options->shifted_reference,
                      "Also score full detail sampled a quarter of a sample off: what a displacement no one sees costs");
    quality->add_option("--pictures", options->pictures, "Write each budget's worst frame, full detail beside it, into this directory");
    quality->callback([options] { benchQuality(*options); });
}

}  // namespace tessera
