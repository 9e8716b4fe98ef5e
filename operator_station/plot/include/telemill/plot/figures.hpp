#pragma once
// The pictures of a recording (see docs/operator_station.md):
//   trajectory_xz.svg  X-Z paths of haptic point, virtual tool and (when
//                      recorded) the machine's reported position over the
//                      scene: the thesis' Fig. 6-1
//   force_flags.svg    coupling force over the time since the run's start
//                      with the device limit, and the limiter flags as bands
//   sampling.svg       the grip path near the top of the bump (mid-run, and
//                      titled so, when the run never gets there) sampled at
//                      the haptic rate and at 100 Hz: the thesis' Fig. 6-2

#include <filesystem>
#include <vector>

namespace telemill::plot {

// Reads RECORDING_DIR/{haptic.csv,analysis.csv,meta.json}; writes into
// out_dir (created). Returns the files written. Throws std::runtime_error
// naming the file that is missing or malformed.
std::vector<std::filesystem::path> make_figures(const std::filesystem::path& recording_dir,
                                                const std::filesystem::path& out_dir);

}  // namespace telemill::plot
