#include "host/pipeline/import_job.hpp"

#include <algorithm>
#include <cstdio>
#include <map>

#include "host/core/errors.hpp"
#include "host/io/densepose_dump.hpp"
#include "host/io/frames.hpp"
#include "host/io/iuv_io.hpp"
#include "host/runtime/memory_budget.hpp"

namespace tuv {

void DensePoseImportJob::declare(ParamTable& t) {
  t.add("person", person,
        "whose IUV is kept where a frame has several detections: largest (the largest box, then the one "
        "overlapping the previous frame's most), best (the highest score) or K (the K-th detection, 0 first)")
      .acceptedWhen(
          [](const std::string& text) {
            try {
              PersonChoice::parse(text);
              return true;
            } catch (const UsageError&) {
              return false;
            }
          },
          "largest | best | K >= 0");
}

namespace {
// Each frame's dump entry, by the stem of the entry's file name. InputError naming the dump for
// an entry twice or a frame with no entry; entries of no frame are left out (a dump of a whole
// folder, a run on part of it).
std::vector<size_t> pairWithFrames(const std::vector<DensePoseImage>& images, const FrameSequence& frames,
                                   const fs::path& dump, size_t& unpaired) {
  std::map<std::string, size_t> byName;
  for (size_t i = 0; i < images.size(); ++i) {
    const std::string name = fs::path(images[i].fileName).stem().string();
    if (!byName.emplace(name, i).second)
      throw InputError(dump.string(), "two entries for frame " + name + " (" + images[i].fileName + ")");
  }
  std::vector<size_t> entry;
  for (const std::string& name : frames.names()) {
    const auto it = byName.find(name);
    if (it == byName.end())
      throw InputError(dump.string(), "no entry for frame " + name + " (" + std::to_string(images.size()) +
                                          " entries, none from a file named " + name + ".*)");
    entry.push_back(it->second);
  }
  unpaired = images.size() - entry.size();
  return entry;
}
// What the user should know: frames left empty, entries left out, frames with several persons.
void warnAbout(const DensePoseImportReport& report, size_t unpaired, const PersonChoice& choice,
               const std::string& person) {
  if (!report.empty.empty()) {
    std::string names;
    for (size_t k = 0; k < std::min<size_t>(report.empty.size(), 5); ++k) names += (k ? ", " : "") + report.empty[k];
    std::fprintf(stderr, "import: warning: %zu frame(s) with no detection%s (%s%s): their IUV is empty\n",
                 report.empty.size(), choice.kind == PersonChoice::Kind::Index ? " of that index" : "", names.c_str(),
                 report.empty.size() > 5 ? ", ..." : "");
  }
  if (unpaired > 0)
    std::fprintf(stderr, "import: %zu entries of the dump are none of the frames: left out\n", unpaired);
  if (report.crowded > 0)
    std::fprintf(stderr, "import: %zu frame(s) with several persons: kept --person %s\n", report.crowded,
                 person.c_str());
}
}  // namespace

DensePoseImportReport runDensePoseImport(const DensePoseImportJob& job) {
  validateOptions(job);
  const PersonChoice choice = PersonChoice::parse(job.person);
  if (job.out.empty()) throw UsageError("import densepose: give --out");
  const FrameSequence frames = FrameSequence::open(job.frames);
  std::string memorySource;
  const uint64_t memory = hostMemoryAvailable(&memorySource);
  const std::vector<DensePoseImage> dumped = readDensePoseDump(job.dump, memory, memorySource);
  size_t unpaired = 0;
  const std::vector<size_t> entry = pairWithFrames(dumped, frames, job.dump, unpaired);
  std::vector<DensePoseImage> images;  // in frame order, for following the person
  for (size_t e : entry) images.push_back(dumped[e]);
  const std::vector<int> person = choosePersons(images, choice);

  makeOutputFolder(job.out);
  const FileLock writing = claimOutputFolder(job.out, job.record);
  if (job.png) makeOutputFolder(job.out / "png");
  DensePoseImportReport report;
  for (size_t i : job.shard.select(frames.size())) {
    const cv::Mat frame = frames.read(i);
    const UvMap iuv = person[i] >= 0 ? pasteDetection(images[i].detections[person[i]], frame.cols, frame.rows)
                                     : UvMap(frame.cols, frame.rows);
    if (person[i] < 0) report.empty.push_back(frames.name(i));
    if (images[i].detections.size() > 1) ++report.crowded;
    if (job.png) writeIuvPng(job.out / "png" / (frames.name(i) + "_IUV.png"), iuv);
    writeIuvNpy(job.out / (frames.name(i) + ".npy"), iuv);
    ++report.frames;
  }
  if (!job.quiet) warnAbout(report, unpaired, choice, job.person);
  return report;
}

}  // namespace tuv
