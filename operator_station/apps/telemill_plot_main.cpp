// telemill-plot RECORDING_DIR OUT_DIR: SVG pictures of a recording.
#include <cstdio>
#include <exception>

#include "telemill/plot/figures.hpp"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr,
                 "usage: telemill-plot RECORDING_DIR OUT_DIR\n"
                 "  reads haptic.csv, analysis.csv and meta.json from RECORDING_DIR and writes\n"
                 "  trajectory_xz.svg (thesis Fig. 6-1), force_flags.svg and sampling.svg (Fig. 6-2)\n");
    return 2;
  }
  try {
    for (const auto& f : telemill::plot::make_figures(argv[1], argv[2])) std::printf("wrote %s\n", f.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "telemill-plot: %s\n", e.what());
    return 1;
  }
  return 0;
}
