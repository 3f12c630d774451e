// tuv import densepose: raw IUV from a detectron2 DensePose dump (host/pipeline/import_job.hpp).
#include <cstdio>

#include "cli/commands.hpp"
#include "host/pipeline/import_job.hpp"

namespace tuv::cli {

Command addImportCommand(CLI::App& root) {
  auto* app = addCommand(root, "import", "raw IUV from other tools' outputs (densepose: detectron2's apply_net dump)");
  app->require_subcommand(1);
  auto* densepose = app->add_subcommand(
      "densepose", "detectron2 DensePose `apply_net.py dump` results -> one full-frame IUV per frame");
  densepose->footer(
      "\nReads DUMP (a pickle or torch.save file: one entry per image with its boxes and chart\n"
      "results) with a restricted unpickler that refuses any class a dump does not hold (a pickle\n"
      "can run code); it runs /usr/bin/python3 with Debian's python3-torch (TUV_PYTHON for another).\n"
      "Each entry pairs with the frame of its file name's stem; each detection's labels and U, V\n"
      "are pasted at its box, clipped at the frame's border, and --person picks one where a frame\n"
      "has several. Writes OUT/<frame>.npy (float I, U, V: DensePose's own UVs), OUT/png/ with --png.\n"
      "Then: tuv run --frames F --iuv OUT --out RUN (or tuv run --densepose DUMP --frames F).");
  struct Flags {
    DensePoseImportJob job;
    ParamTable params;
  };
  auto f = std::make_shared<Flags>();
  DensePoseImportJob& job = f->job;
  densepose->add_option("dump", job.dump, "the dump (apply_net.py dump --output)")->required();
  densepose->add_option("--frames", job.frames, "the frames apply_net read (their sizes and names)")->required();
  densepose->add_option("--out", job.out, "output folder")->required();
  job.declare(f->params);
  addParamFlags(*densepose, f->params);
  densepose->add_flag("--png", job.png, "also write DensePose PNGs (OUT/png/<frame>_IUV.png)");
  densepose->add_flag("--quiet", job.quiet, "no warnings");
  return {densepose, [f, densepose] {
            f->job.record = outputRecord(*densepose);
            const DensePoseImportReport r = runDensePoseImport(f->job);
            std::printf("import: %zu frame(s) in %s\n", r.frames, f->job.out.string().c_str());
            return 0;
          }};
}

}  // namespace tuv::cli
