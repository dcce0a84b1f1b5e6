// Frame decoding and validation (frame_decode.h).
#include "service/daemon/frame_decode.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"

namespace wingman::daemon {
namespace {

using wingman::v1::PixelFormat;

std::string SizeText(int w, int h) { return absl::StrCat(w, "x", h); }

bool StartsWith(const std::string& s, const char* magic, size_t n) {
  return s.size() >= n && s.compare(0, n, magic, n) == 0;
}

absl::StatusOr<DecodedFrame> DecodeEncoded(wingman::v1::Frame* frame, cv::Size expected) {
  const std::string& data = frame->data();
  const bool jpeg = frame->format() == wingman::v1::PIXEL_FORMAT_JPEG;
  const char* name = jpeg ? "JPEG" : "PNG";
  if (data.empty()) return absl::InvalidArgumentError(absl::StrCat("frame: empty ", name, " data"));
  if (jpeg) {
    if (!StartsWith(data, "\xFF\xD8", 2)) {
      return absl::InvalidArgumentError("frame: data is not a JPEG (no SOI marker)");
    }
    // libjpeg decodes a truncated stream with a warning and grey fill: require the EOI marker.
    if (data.size() < 4 || data.compare(data.size() - 2, 2, "\xFF\xD9", 2) != 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("frame: JPEG data truncated (", data.size(), " bytes, no EOI marker)"));
    }
    // The frame size from the start-of-frame segment, checked before anything is allocated.
    auto byte = [&](size_t at) { return static_cast<unsigned char>(data[at]); };
    size_t at = 2;
    while (at + 9 < data.size() && byte(at) == 0xFF) {
      const unsigned marker = byte(at + 1);
      const size_t length = (static_cast<size_t>(byte(at + 2)) << 8) | byte(at + 3);
      const bool sof = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 &&
                       marker != 0xCC;
      if (sof) {
        const int h = (byte(at + 5) << 8) | byte(at + 6);
        const int w = (byte(at + 7) << 8) | byte(at + 8);
        if (w != expected.width || h != expected.height) {
          return absl::InvalidArgumentError(absl::StrCat(
              "frame: JPEG is ", w, "x", h, ", the session's image size is ",
              SizeText(expected.width, expected.height)));
        }
        break;
      }
      at += 2 + length;
    }
  } else {
    if (!StartsWith(data, "\x89PNG\r\n\x1a\n", 8)) {
      return absl::InvalidArgumentError("frame: data is not a PNG (bad signature)");
    }
    // The IHDR chunk follows the signature: width and height, big-endian, at bytes 16..23.
    if (data.size() < 24) {
      return absl::InvalidArgumentError(absl::StrCat("frame: PNG data truncated (", data.size(),
                                                     " bytes)"));
    }
    auto be32 = [&](size_t at) {
      return (static_cast<uint32_t>(static_cast<unsigned char>(data[at])) << 24) |
             (static_cast<uint32_t>(static_cast<unsigned char>(data[at + 1])) << 16) |
             (static_cast<uint32_t>(static_cast<unsigned char>(data[at + 2])) << 8) |
             static_cast<uint32_t>(static_cast<unsigned char>(data[at + 3]));
    };
    const uint32_t w = be32(16), h = be32(20);
    if (w != static_cast<uint32_t>(expected.width) || h != static_cast<uint32_t>(expected.height)) {
      return absl::InvalidArgumentError(absl::StrCat("frame: PNG is ", w, "x", h,
                                                     ", the session's image size is ",
                                                     SizeText(expected.width, expected.height)));
    }
    if (data.size() < 12 || data.compare(data.size() - 8, 4, "IEND", 4) != 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("frame: PNG data truncated (", data.size(), " bytes, no IEND chunk)"));
    }
  }
  DecodedFrame out;
  try {
    const cv::Mat buf(1, static_cast<int>(data.size()), CV_8UC1,
                      const_cast<char*>(data.data()));
    out.image = cv::imdecode(buf, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("frame: ", name, " decoding failed: ", e.what()));
  }
  if (out.image.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("frame: ", name, " data could not be decoded (", data.size(), " bytes)"));
  }
  if (out.image.size() != expected) {
    return absl::InvalidArgumentError(absl::StrCat(
        "frame: ", name, " decodes to ", SizeText(out.image.cols, out.image.rows),
        ", the session's image size is ", SizeText(expected.width, expected.height)));
  }
  switch (out.image.type()) {
    case CV_8UC1:
    case CV_8UC3:
    case CV_16UC1:
      break;
    case CV_8UC4:
      cv::cvtColor(out.image, out.image, cv::COLOR_BGRA2BGR);
      break;
    case CV_16UC3:
    case CV_16UC4:
      return absl::InvalidArgumentError(
          absl::StrCat("frame: 16-bit colour ", name, " is not supported (gray16 or 8-bit only)"));
    default:
      return absl::InvalidArgumentError(absl::StrCat("frame: unsupported ", name, " pixel type"));
  }
  frame->clear_data();
  return out;
}

}  // namespace

const char* PixelFormatName(PixelFormat format) {
  switch (format) {
    case wingman::v1::PIXEL_FORMAT_GRAY8:
      return "GRAY8";
    case wingman::v1::PIXEL_FORMAT_GRAY16:
      return "GRAY16";
    case wingman::v1::PIXEL_FORMAT_BGR8:
      return "BGR8";
    case wingman::v1::PIXEL_FORMAT_JPEG:
      return "JPEG";
    case wingman::v1::PIXEL_FORMAT_PNG:
      return "PNG";
    default:
      return "UNSPECIFIED";
  }
}

absl::StatusOr<DecodedFrame> DecodeFrame(wingman::v1::Frame* frame, cv::Size expected) {
  int bpp = 0, type = 0;
  switch (frame->format()) {
    case wingman::v1::PIXEL_FORMAT_GRAY8:
      bpp = 1;
      type = CV_8UC1;
      break;
    case wingman::v1::PIXEL_FORMAT_GRAY16:
      bpp = 2;
      type = CV_16UC1;
      break;
    case wingman::v1::PIXEL_FORMAT_BGR8:
      bpp = 3;
      type = CV_8UC3;
      break;
    case wingman::v1::PIXEL_FORMAT_JPEG:
    case wingman::v1::PIXEL_FORMAT_PNG:
      return DecodeEncoded(frame, expected);
    default:
      return absl::InvalidArgumentError(
          absl::StrCat("frame: pixel format ", static_cast<int>(frame->format()),
                       " unspecified or unknown (GRAY8, GRAY16, BGR8, JPEG or PNG)"));
  }
  const uint64_t w = frame->width(), h = frame->height();
  if (w != static_cast<uint64_t>(expected.width) || h != static_cast<uint64_t>(expected.height)) {
    return absl::InvalidArgumentError(
        absl::StrCat("frame: size ", w, "x", h, " differs from the session's image size ",
                     SizeText(expected.width, expected.height)));
  }
  const uint64_t row = w * bpp;
  const uint64_t stride = frame->stride_bytes() == 0 ? row : frame->stride_bytes();
  if (stride < row) {
    return absl::InvalidArgumentError(absl::StrCat("frame: stride ", stride, " bytes < width ",
                                                   w, " x ", bpp, " bytes per pixel"));
  }
  if (bpp == 2 && stride % 2 != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("frame: stride ", stride, " bytes is odd for GRAY16"));
  }
  const uint64_t need = stride * (h - 1) + row;
  if (frame->data().size() < need) {
    return absl::InvalidArgumentError(
        absl::StrCat("frame: ", PixelFormatName(frame->format()), " data truncated: ",
                     frame->data().size(), " bytes, ", w, "x", h, " with stride ", stride,
                     " needs ", need));
  }
  DecodedFrame out;
  out.storage = std::move(*frame->mutable_data());
  frame->clear_data();
  out.image = cv::Mat(static_cast<int>(h), static_cast<int>(w), type, out.storage.data(),
                      static_cast<size_t>(stride));
  return out;
}

}  // namespace wingman::daemon
