// Conversions at the edge of the daemon: wingman.v1 messages to the core's option structs and
// back, and absl::Status to grpc::Status (the one place that maps them).
#ifndef WINGMAN_SERVICE_DAEMON_CONVERT_H_
#define WINGMAN_SERVICE_DAEMON_CONVERT_H_

#include <grpcpp/support/status.h>

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "service/geometry/camera.h"
#include "service/geometry/follow.h"
#include "service/geometry/range_bearing.h"
#include "service/tracker/tracker.h"
#include "wingman/v1/wingman.pb.h"

namespace wingman::daemon {

// absl::Status -> grpc::Status with the same code and message.
grpc::Status ToGrpc(const absl::Status& status);

// Every set field of the proto over the defaults of wingman::TrackerOptions, then Validate().
absl::StatusOr<TrackerOptions> ToTrackerOptions(const wingman::v1::TrackerOptions& proto);

// geometry.size_reference, or `unset` where the field is not set (or UNSPECIFIED);
// INVALID_ARGUMENT for an unknown value.
absl::StatusOr<geometry::SizeReference> ToSizeReference(const wingman::v1::GeometryOptions& proto,
                                                        geometry::SizeReference unset);
wingman::v1::SizeReference FromSizeReference(geometry::SizeReference reference);

// Geometry options for a target of `target_size_m`, validated; `unset_reference` is the size
// reference where the proto names none.
absl::StatusOr<geometry::RangeBearingOptions> ToRangeBearingOptions(
    const wingman::v1::GeometryOptions& proto, double target_size_m,
    geometry::SizeReference unset_reference);

absl::StatusOr<geometry::FollowOptions> ToFollowOptions(const wingman::v1::FollowOptions& proto);

// Inline intrinsics to a camera model (not validated here).
geometry::CameraModel ToCameraModel(const wingman::v1::CameraIntrinsics& proto);
void FromCameraModel(const geometry::CameraModel& camera, wingman::v1::CameraIntrinsics* proto);

absl::StatusOr<geometry::RigidTransform> ToTransform(const wingman::v1::Transform& proto);
void FromTransform(const geometry::RigidTransform& transform, wingman::v1::Transform* proto);

// A box of the API, checked: finite, both sides >= 1 pixel, and overlapping the image (it may
// reach past the border). INVALID_ARGUMENT naming the problem.
absl::StatusOr<cv::Rect2f> ToBox(const wingman::v1::Box& proto, cv::Size image_size);
void FromBox(const cv::Rect2f& box, wingman::v1::Box* proto);

wingman::v1::TrackStatus FromTrackStatus(TrackStatus status);

// Fills the geometry part of a RangeBearing message.
void FromRangeBearing(const geometry::RangeBearing& rb, wingman::v1::RangeBearing* proto);

}  // namespace wingman::daemon

#endif  // WINGMAN_SERVICE_DAEMON_CONVERT_H_
