#pragma once
// What a study measured and where it keeps it. Every run (a point of the grid, one repeat)
// is one row of DIR/runs.csv, appended as soon as the run ends, so that an interrupted study
// resumes where it stopped; DIR/runs/pPPP-rR.csv holds the run's per-frame measurements.
// From runs.csv come DIR/results.csv (per point: the median of each measurement over its
// repeats, with the smallest and largest beside it) and DIR/tables.md.

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "study_file.h"
#include "wall_run.h"

namespace tessera {

// The measurements of one run, by name, in the order of studyMetricNames().
const std::vector<std::string>& studyMetricNames();
std::vector<double> studyMetrics(const WallRunResult& result, const WallLayout& layout, uint64_t skip_frames);

struct StudyRun {
    uint32_t point = 0;
    uint32_t repeat = 0;
    std::string status;  // "ok" or "failed: why"
    double seconds = 0.0;
    std::vector<double> metrics;  // empty when it failed
};

class StudyRunLog {
public:
    // Opens DIR/runs.csv: reads the runs of an earlier, interrupted start of the same study,
    // or starts the file. Throws InputError when it holds another study's runs.
    StudyRunLog(const std::filesystem::path& dir, const StudySpec& spec, const std::vector<StudyPoint>& points);

    bool done(uint32_t point, uint32_t repeat) const { return done_.count({point, repeat}) > 0; }
    const std::vector<StudyRun>& runs() const { return runs_; }
    // Appends the run's row and flushes it to the file.
    void append(const StudyPoint& point, const StudyRun& run);

private:
    std::filesystem::path file_;
    std::vector<StudyRun> runs_;
    std::map<std::pair<uint32_t, uint32_t>, bool> done_;
};

// results.csv and tables.md from the runs; returns tables.md's text.
std::string writeStudyResults(const std::filesystem::path& dir, const StudySpec& spec, const std::vector<StudyPoint>& points,
                              const std::vector<StudyRun>& runs);

}  // namespace tessera
