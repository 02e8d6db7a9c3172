// stepover render SCENE.json --out DIR: one stereo pair with its exact ground truth
// (contract: "A rendered stereo pair").
#include <cstdio>
#include <string>

#include "app/command.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/threads.h"
#include "render/scene.h"
#include "render/stereo_pair.h"

namespace stepover::app {
namespace {

struct RenderArgs {
  std::string scene;
  std::string out;
  int threads = 0;
  bool quiet = false;
};

CommandRegistrar reg(
    "render", "Render one stereo pair of a scene file, with its ground truth, into a folder",
    [](CLI::App& sub) -> Runner {
      auto args = std::make_shared<RenderArgs>();
      sub.add_option("scene", args->scene, "Scene file (JSON, see the contract)")->required();
      sub.add_option("--out", args->out,
                     "Output folder (created): left/right.png, calib.yml, calib.txt, depth_*.exr, disp0/1.pfm, "
                     "mask_*.png, occlusion_left.png, truth.json (written last)")
          ->required();
      AddThreadsOption(sub, args->threads);
      sub.add_flag("--quiet", args->quiet, "No progress on stderr");
      return [args]() -> int {
        const render::Scene scene = render::LoadScene(args->scene);
        CheckWritableDir(args->out);  // a read-only --out fails now, not after the render
        ThreadLimit limit(args->threads);
        render::RenderOptions options;
        options.progress = !args->quiet;
        const render::StereoPair pair = render::RenderStereoPair(scene, options);
        render::WriteStereoPair(args->out, pair);
        if (!args->quiet)
          std::fprintf(stderr, "rendered %s (%dx%d, spp %d) in %.0f ms on %d threads -> %s\n", scene.name.c_str(),
                       scene.camera.width, scene.camera.height, scene.render.spp, pair.render_ms, limit.threads(),
                       args->out.c_str());
        return 0;
      };
    });

}  // namespace
}  // namespace stepover::app
