#include "render/image.h"

#include <fmt/format.h>
#include <png.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "base/atomic_file.h"
#include "base/error.h"
#include "base/numbers.h"

namespace polyopt {

void write_pfm(const Image& image, const std::string& path) {
  std::ostringstream out;
  out << "PF\n" << image.width << " " << image.height << "\n-1.0\n";  // negative scale: little-endian
  for (int y = image.height - 1; y >= 0; --y)
    out.write(reinterpret_cast<const char*>(image.at(0, y)),
              static_cast<std::streamsize>(3 * image.width * sizeof(float)));
  write_file_atomically(path, out.str());
}

Image read_pfm(std::istream& in, const std::string& where) {
  std::string magic;
  Image image;
  double scale = 0;
  if (!(in >> magic) || magic != "PF")
    throw Error(where, fmt::format("not a colour PFM: it starts with '{}', expected 'PF'", magic.substr(0, 16)));
  if (!(in >> image.width >> image.height >> scale) || image.width <= 0 || image.height <= 0 || image.width > 65536 ||
      image.height > 65536)
    throw Error(where,
                "bad PFM header: expected positive width and height (at "
                "most 65536) and a scale");
  if (scale > 0) throw Error(where, "big-endian PFM (positive scale) is not supported");
  in.get();  // the single whitespace after the scale
  image.rgb.resize(3 * static_cast<std::size_t>(image.width) * image.height);
  for (int y = image.height - 1; y >= 0; --y)
    if (!in.read(reinterpret_cast<char*>(image.at(0, y)),
                 static_cast<std::streamsize>(3 * image.width * sizeof(float))))
      throw Error(where, fmt::format("truncated PFM: {} x {} pixels announced", image.width, image.height));
  return image;
}

Image read_pfm(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path, std::string("cannot open: ") + std::strerror(errno));
  return read_pfm(in, path);
}

namespace {
unsigned char srgb8(double linear) {
  const double c = std::isfinite(linear) ? std::min(1.0, std::max(0.0, linear)) : 0.0;
  const double s = c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1 / 2.4) - 0.055;
  return static_cast<unsigned char>(std::lround(255 * s));
}
void append_png(png_structp png, png_bytep data, png_size_t length) {
  static_cast<std::string*>(png_get_io_ptr(png))->append(reinterpret_cast<const char*>(data), length);
}
}  // namespace

void write_png(const Image& image, const std::string& path, double exposure) {
  std::string bytes;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) throw Error(path, "libpng could not start");
  std::vector<unsigned char> row(3 * static_cast<std::size_t>(image.width));
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    throw Error(path, "libpng failed to encode the image");
  }
  png_set_write_fn(png, &bytes, append_png, nullptr);
  png_set_IHDR(png, info, image.width, image.height, 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_sRGB(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
  png_write_info(png, info);
  const double gain = std::exp2(exposure);
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width * 3; ++x)
      row[x] = srgb8(gain * static_cast<double>(image.rgb[3 * static_cast<std::size_t>(y) * image.width + x]));
    png_write_row(png, row.data());
  }
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  write_file_atomically(path, bytes);
}

namespace {
double srgb_to_linear(double s) { return s <= 0.04045 ? s / 12.92 : std::pow((s + 0.055) / 1.055, 2.4); }
}  // namespace

Image read_png(const std::string& bytes, const std::string& where, std::size_t max_pixels) {
  // libpng's simplified API: it converts every PNG colour type to 8-bit RGB.
  png_image png{};
  png.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_memory(&png, bytes.data(), bytes.size()))
    throw Error(where, std::string("not a readable PNG: ") + png.message);
  if (static_cast<std::size_t>(png.width) * png.height > max_pixels) {
    png_image_free(&png);
    throw Error(where,
                fmt::format("the PNG is {} x {} pixels: more than the {} allowed", png.width, png.height, max_pixels));
  }
  png.format = PNG_FORMAT_RGB;
  std::vector<unsigned char> pixels(PNG_IMAGE_SIZE(png));
  if (!png_image_finish_read(&png, nullptr, pixels.data(), 0, nullptr))
    throw Error(where, std::string("not a readable PNG: ") + png.message);
  Image image;
  image.width = static_cast<int>(png.width);
  image.height = static_cast<int>(png.height);
  float linear[256];
  for (int v = 0; v < 256; ++v) linear[v] = static_cast<float>(srgb_to_linear(v / 255.0));
  image.rgb.resize(pixels.size());
  for (std::size_t i = 0; i < pixels.size(); ++i) image.rgb[i] = linear[pixels[i]];
  return image;
}

Image read_png(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path, std::string("cannot open: ") + std::strerror(errno));
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return read_png(bytes.str(), path);
}

ImageDifference compare_images(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height)
    throw Error("--compare",
                fmt::format("the images differ in size: {} x {} and {} x {}", a.width, a.height, b.width, b.height));
  ImageDifference d;
  double sum = 0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) {
    const double e = static_cast<double>(a.rgb[i]) - static_cast<double>(b.rgb[i]);
    sum += e * e;
    d.peak = std::max(d.peak, static_cast<double>(a.rgb[i]));
  }
  d.rms = std::sqrt(sum / std::max<std::size_t>(1, a.rgb.size()));
  d.psnr_db = d.rms > 0 ? 20 * std::log10(d.peak / d.rms) : kInfinity;
  return d;
}

}  // namespace polyopt
