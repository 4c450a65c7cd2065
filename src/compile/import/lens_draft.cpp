#include "compile/import/lens_draft.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <filesystem>

#include "base/error.h"
#include "base/numbers.h"
#include "base/suggest.h"
#include "optics/material.h"
#include "optics/paraxial.h"

namespace polyopt {

bool parse_number(const std::string& word, double& value) {
  if (word.empty()) return false;
  char* end = nullptr;
  value = std::strtod(word.c_str(), &end);
  return end == word.c_str() + word.size() && std::isfinite(value);
}

std::string upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

int whole_number(double value, const std::string& what, const std::string& where) {
  if (!(std::abs(value) <= 1e9) || value != std::floor(value))
    throw Error(where, fmt::format("{} must be a whole number, got {}", what, value));
  return static_cast<int>(value);
}

namespace {

/// Upper case without blanks, underscores and (optionally) hyphens.
std::string glass_key(const std::string& name, bool ignore_hyphens) {
  std::string key;
  for (const char ch : name) {
    const auto c = static_cast<unsigned char>(ch);
    if (std::isspace(c) || c == '_' || (ignore_hyphens && c == '-')) continue;
    key += static_cast<char>(std::toupper(c));
  }
  return key;
}

OpticalMaterial material_of(const nlohmann::ordered_json& m) {
  if (m.is_string()) return OpticalMaterial(m.get<std::string>());
  if (m.contains("n")) return OpticalMaterial::constant(m.at("n").get<double>());
  return OpticalMaterial::from_abbe(m.at("nd").get<double>(), m.at("vd").get<double>());
}

/// The draft as a Lens for paraxial traces (rims and the stop do not matter to them).
Lens paraxial_lens(const LensDraft& d) {
  Lens lens;
  lens.name = d.name;
  lens.wavelength_nm = d.wavelength_nm;
  lens.object_at_infinity = d.object_at_infinity;
  lens.object_distance_mm = d.object_distance_mm;
  for (std::size_t i = 0; i < d.surfaces.size(); ++i) {
    const DraftSurface& ds = d.surfaces[i];
    Surface s;
    s.radius = ds.radius;
    s.thickness = ds.thickness;
    s.semi_diameter = ds.semi_diameter > 0 ? ds.semi_diameter : 1.0;
    s.conic = ds.conic;
    s.aspheric = ds.aspheric;
    s.reflect = ds.reflect;
    try {
      s.material = material_of(ds.material);
    } catch (const Error& e) {
      throw Error(d.where + ": " + ds.origin, e.what());
    }
    lens.surfaces.push_back(s);
  }
  return lens;
}

/// Height of a paraxial ray (x0, u0 on the first vertex plane) at the vertex of surface i.
double height_at(const Lens& lens, std::size_t i, double x0, double u0) {
  TransferMatrix mx, my;
  transfer_matrices(lens, i + 1, lens.wavelength_nm, mx, my);
  return my.A * x0 + my.B * u0;
}

/// The largest semi-diameter the surface's shape allows (infinite for a plane).
double largest_semi_diameter(const DraftSurface& s) {
  if (s.radius == 0.0) return INFINITY;
  const double q = 1.0 + s.conic;
  return q > 0 ? std::abs(s.radius) / std::sqrt(q) : kInfinity;
}

}  // namespace

std::string find_catalogue_glass(const std::string& name, const std::vector<std::string>& makers, bool ignore_hyphens) {
  static const std::vector<std::string> names = OpticalMaterial::catalogue_names();
  const std::string key = glass_key(name, ignore_hyphens);
  if (key.empty()) return "";
  // The file's own catalogues first, those loaded from AGF files included.
  for (const std::string& maker : makers) {
    try {
      const OpticalMaterial m(maker + ":" + name);
      return m.maker() + ":" + m.name();
    } catch (const Error&) {
    }
  }
  auto find_in = [&](const std::string& maker) -> std::string {
    for (const std::string& qualified : names) {
      const auto colon = qualified.find(':');
      if (!maker.empty() && upper(qualified.substr(0, colon)) != upper(maker)) continue;
      if (glass_key(qualified.substr(colon + 1), ignore_hyphens) == key) return qualified;
    }
    return "";
  };
  for (const std::string& maker : makers)
    if (std::string found = find_in(maker); !found.empty()) return found;
  // Unqualified: the maker order of polyopt's own name lookup.
  try {
    const OpticalMaterial m(name);
    return m.maker() + ":" + m.name();
  } catch (const Error&) {
  }
  return find_in("");
}

std::string glass_suggestion(const std::string& name) {
  try {
    (void)OpticalMaterial(name);
  } catch (const Error& e) {
    const std::string what = e.what();
    const auto at = what.find(" (did you mean");
    if (at != std::string::npos) return what.substr(at);
  }
  return "";
}

ImportedLens finish_draft(LensDraft d) {
  if (d.surfaces.empty()) throw Error(d.where, "the file describes no surfaces between the object and the image");
  if (d.name.empty()) {
    // A file without a title: its name without directory and extension.
    d.name = std::filesystem::path(d.where).stem().string();
  }
  Lens lens = paraxial_lens(d);
  const std::size_t n = d.surfaces.size();

  TransferMatrix mx, my;
  transfer_matrices(lens, n, d.wavelength_nm, mx, my);
  const double efl = my.C != 0.0 ? -1.0 / my.C : kInfinity;

  // The image plane at the paraxial focus where the file has no image distance.
  if (!d.image_distance_given) {
    const ParaxialData p = paraxial(lens, d.wavelength_nm);
    if (!std::isfinite(p.y.image_distance))
      throw Error(d.where, "the file gives no image distance and the lens has no paraxial focus (it is afocal)");
    d.surfaces.back().thickness = p.y.image_distance;
    lens.surfaces.back().thickness = p.y.image_distance;
    d.notes.push_back(fmt::format("the last thickness is the paraxial image distance, {:.6g} mm (the file gives none)",
                                  p.y.image_distance));
  }

  // The paraxial marginal and chief rays, through the stop the file marks (its first surface
  // when it marks none), as lens-design programs size the clear apertures they are not given.
  const std::size_t pupil_stop = d.marked_stop >= 0 ? static_cast<std::size_t>(d.marked_stop) : 0;
  TransferMatrix sx, sy;
  transfer_matrices(lens, pupil_stop + 1, d.wavelength_nm, sx, sy);
  const double ep_position = sy.A != 0.0 ? sy.B / sy.A : 0.0;
  double ep = d.entrance_pupil_semi_diameter;
  if (!(ep > 0) && d.f_number > 0 && std::isfinite(efl)) ep = std::abs(efl) / (2.0 * d.f_number);
  const double s0 = d.object_distance_mm;
  double marginal_x = 0, marginal_u = 0;
  if (ep > 0) {
    if (d.object_at_infinity) {
      marginal_x = ep;
    } else {
      marginal_u = ep / (s0 + ep_position);
      marginal_x = marginal_u * s0;
    }
  }
  // The chief ray of the largest field, and the image height it reaches.
  double chief_x = 0, chief_u = 0, image_height = NAN;
  const double magnification = d.object_at_infinity ? 0.0 : paraxial(lens, d.wavelength_nm).y.magnification;
  if (d.object_at_infinity) {
    double slope = NAN;
    if (d.field_angle_deg > 0)
      slope = std::tan(d.field_angle_deg * M_PI / 180.0);
    else if (d.image_height_mm > 0 && std::isfinite(efl))
      slope = d.image_height_mm / std::abs(efl);
    if (slope > 0) {
      chief_u = slope;
      chief_x = -ep_position * slope;
      image_height = std::isfinite(efl) ? std::abs(efl) * slope : kNaN;
    }
  } else {
    double object_height = d.object_height_mm;
    if (!(object_height > 0) && d.image_height_mm > 0 && magnification != 0.0)
      object_height = d.image_height_mm / std::abs(magnification);
    if (object_height > 0) {
      chief_u = -object_height / (s0 + ep_position);
      chief_x = object_height + s0 * chief_u;
      image_height = std::abs(magnification * object_height);
    }
  }

  // Semi-diameters the file does not give: the marginal plus the chief ray height (5 % more,
  // so that the stop stays the rim that limits the axial beam); the stop the marginal ray's.
  std::vector<std::size_t> estimated;
  for (std::size_t i = 0; i < n; ++i) {
    DraftSurface& s = d.surfaces[i];
    if (s.semi_diameter > 0) continue;
    if (!(ep > 0))
      throw Error(d.where + ": " + s.origin,
                  "the surface has no semi-diameter, and the file gives no entrance pupil diameter or f-number to "
                  "derive one from");
    const double hm = std::abs(height_at(lens, i, marginal_x, marginal_u));
    const double hc = std::abs(height_at(lens, i, chief_x, chief_u));
    double sd = i == pupil_stop && d.marked_stop >= 0 ? hm : 1.05 * (hm + hc);
    const double limit = largest_semi_diameter(s);
    if (sd >= limit) sd = 0.99 * limit;
    s.semi_diameter = sd;
    estimated.push_back(i);
  }
  for (const DraftSurface& s : d.surfaces)
    if (s.obscuration > 0 && !(s.obscuration < s.semi_diameter))
      throw Error(d.where + ": " + s.origin,
                  fmt::format("the central obscuration's radius {:.6g} mm is not below the surface's semi-diameter "
                              "{:.6g} mm: it would block the whole aperture",
                              s.obscuration, s.semi_diameter));
  if (!estimated.empty()) {
    std::string list;
    for (std::size_t k = 0; k < estimated.size(); ++k) list += (k ? ", " : "") + std::to_string(estimated[k]);
    d.notes.push_back(fmt::format(
        "semi-diameters of surfaces {} estimated from the paraxial marginal ray (entrance pupil semi-diameter {:.6g} "
        "mm) and chief ray of the largest field (the file gives none)",
        list, ep));
  }

  // The sensor: the image circle of the largest field, with a 3:2 frame inscribed.
  if (!(image_height > 0)) {
    image_height = 0.05 * (std::isfinite(efl) ? std::abs(efl) : 100.0);
    d.notes.push_back(
        fmt::format("the file gives no field; the sensor's half-diagonal is set to 5 % of the focal length, {:.4g} mm",
                    image_height));
  }
  const double sensor_w = 2 * image_height * 3 / std::sqrt(13.0), sensor_h = 2 * image_height * 2 / std::sqrt(13.0);

  // The stop: polyopt's marked stop is a plane in air; a file's stop that is not becomes the
  // rim that limits the axial beam (lens-design programs' rule for lenses without a stop).
  int stop = -1;
  if (d.marked_stop >= 0) {
    const DraftSurface& s = d.surfaces[static_cast<std::size_t>(d.marked_stop)];
    const bool air_before = d.marked_stop == 0 || lens.medium_before(static_cast<std::size_t>(d.marked_stop)).is_air();
    const bool air_after = lens.surfaces[static_cast<std::size_t>(d.marked_stop)].material.is_air();
    std::string why;
    if (s.reflect)
      why = "a mirror";
    else if (s.radius != 0.0 || s.conic != 0.0 || !s.aspheric.empty())
      why = "curved";
    else if (!air_before || !air_after)
      why = "in glass";
    if (why.empty()) {
      stop = d.marked_stop;
    } else {
      for (std::size_t i = 0; i < n; ++i) lens.surfaces[i].semi_diameter = d.surfaces[i].semi_diameter;
      const std::size_t rule = find_aperture_stop(lens, d.wavelength_nm);
      d.notes.push_back(fmt::format(
          "the file's stop, surface {}, is {} (polyopt's marked stop is a plane in air): the stop is the rim that "
          "limits the axial beam, surface {}{}",
          d.marked_stop, why, rule, rule == static_cast<std::size_t>(d.marked_stop) ? ", the same" : ""));
    }
  } else {
    d.notes.push_back("the file marks no stop: the stop is the rim that limits the axial beam");
  }
  if (!d.skipped.empty()) {
    std::string list;
    for (const auto& r : d.skipped) list += (list.empty() ? "" : " ") + r;
    d.notes.push_back("skipped records without optical meaning here: " + list);
  }

  // The prescription.
  nlohmann::ordered_json j;
  j["name"] = d.name;
  j["source"] = "imported by polyopt import from " + d.where + " (" + d.format + ")";
  j["wavelength_nm"] = d.wavelength_nm;
  j["object_distance_mm"] = d.object_at_infinity ? nlohmann::ordered_json("infinity") : nlohmann::ordered_json(s0);
  j["sensor"] = {{"width_mm", sensor_w}, {"height_mm", sensor_h}};
  std::string notes;
  for (const auto& note : d.notes) notes += (notes.empty() ? "" : "; ") + note;
  if (!notes.empty()) j["notes"] = notes;
  // Absolute, so that the prescription finds them wherever it is written.
  if (!d.glass_catalogs.empty()) j["glass_catalogs"] = d.glass_catalogs;
  j["surfaces"] = nlohmann::ordered_json::array();
  for (std::size_t i = 0; i < n; ++i) {
    const DraftSurface& s = d.surfaces[i];
    nlohmann::ordered_json o;
    if (static_cast<int>(i) == stop) {
      o["stop"] = true;
    } else {
      o["radius"] = s.radius;
      if (s.conic != 0.0) o["conic"] = s.conic;
      if (!s.aspheric.empty()) o["aspheric"] = s.aspheric;
      if (s.reflect) o["reflect"] = true;
    }
    o["thickness"] = s.thickness;
    o["material"] = s.material;
    o["semi_diameter"] = s.semi_diameter;
    if (s.obscuration > 0) o["obscuration"] = s.obscuration;
    o["comment"] = s.origin;
    j["surfaces"].push_back(o);
  }
  return {j, d.notes, d.warnings};
}

}  // namespace polyopt
