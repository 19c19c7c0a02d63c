#pragma once
// load_frame for a stream of frames: the same image, statistics and errors, into a SetupFrame
// whose memory is reused, with the fast multithreaded projection. Once the buffers have grown
// to the largest frame, a KITTI .bin or .npy frame is read and projected with no allocation.

#include <string>

#include "lidarq/frame_setup.hpp"
#include "lidarq/io.hpp"
#include "lidarq/projector.hpp"

namespace lidarq {

class FrameReader {
 public:
  /// `setup` must outlive the reader; `threads` as Projector's (0: one per core).
  explicit FrameReader(const FrameSetup& setup, int threads = 0);

  /// load_frame(path, setup) into `out`, reusing its vectors (a SetupFrame handed back from
  /// an earlier frame recycles its image).
  Status load(const std::string& path, SetupFrame& out);

  /// frame_image(cloud, setup) into `out` on the reader's projector (its thread count, not one
  /// per core): a cloud read elsewhere, a capture's or bag's frame (no labels, and errors
  /// without a path, as frame_image's).
  Status image_of(const PointCloud& cloud, SetupFrame& out);
  /// frame_image(image, setup) into `out`: a capture's range image taken as it is, swapped
  /// with out's (`image` leaves holding out's old buffers, to be filled again).
  Status image_of(RangeImage& image, SetupFrame& out);

  /// With `on`, load() leaves a cloud unprojected for the device to project
  /// (FallbackScorer::start_points): out.cloud holds its points in the sensor frame (labels
  /// attached), out.image and out.stats are left for the scorer to fill, and out.warnings is
  /// empty: the input checks need the projection's statistics (check_cloud after scoring).
  /// Only for rows from elevation; range images load as ever.
  void keep_points(bool on) { keep_points_ = on; }

 private:
  // A range image checked against the setup and swapped into `out`.
  Status take_image(RangeImage& image, SetupFrame& out);
  // The projection, the grid check and the input checks of a cloud in the sensor frame.
  Status project(const PointCloud& cloud, SetupFrame& out);

  const FrameSetup& setup_;
  ReadOptions read_;  // the setup's, without the beam table (as read_frame(path, setup))
  ReadBuffers buffers_;
  Frame frame_;
  PointCloud moved_;  // image_of's cloud moved into the sensor frame (an extrinsic), reused
  Projector projector_;
  bool keep_points_ = false;
};

}  // namespace lidarq
