// Linear RGB images: PFM in and out (floats, as rendered), PNG out (sRGB, 8
// bits, libpng) and in (scene textures), and the RMS / PSNR between two renders.
#pragma once

#include <istream>
#include <string>
#include <vector>

namespace polyopt {

struct Image {
  int width = 0, height = 0;
  std::vector<float> rgb;  ///< row-major from the top row, 3 floats per pixel, linear
  float* at(int x, int y) { return &rgb[3 * (static_cast<std::size_t>(y) * width + x)]; }
  const float* at(int x, int y) const { return &rgb[3 * (static_cast<std::size_t>(y) * width + x)]; }
};

/// Writes `image` as a colour PFM (little-endian, rows bottom to top as the
/// format wants).
void write_pfm(const Image& image, const std::string& path);
/// Reads a colour PFM ("PF"); throws Error naming `where` on anything else.
Image read_pfm(std::istream& in, const std::string& where);
Image read_pfm(const std::string& path);
/// Writes sRGB 8-bit PNG: each linear value times 2^exposure, clamped to [0,
/// 1], sRGB-encoded.
void write_png(const Image& image, const std::string& path, double exposure = 0);

/// Reads a PNG (any bit depth and colour type libpng reads: grey, palette, alpha dropped) as
/// linear RGB, undoing the sRGB encoding; throws Error naming `where` when it is not one, or is
/// larger than `max_pixels`.
Image read_png(const std::string& bytes, const std::string& where, std::size_t max_pixels = std::size_t{1} << 24);
Image read_png(const std::string& path);

struct ImageDifference {
  double rms = 0;      ///< root mean square over all channels of all pixels
  double peak = 0;     ///< largest value of the reference
  double psnr_db = 0;  ///< 20 log10(peak / rms); infinite when equal
};
/// Throws Error when the sizes differ.
ImageDifference compare_images(const Image& reference, const Image& test);

}  // namespace polyopt
