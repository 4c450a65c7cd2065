// "Did you mean" support: edit distance and nearest-name lists for unknown keys and names.
#pragma once

#include <string>
#include <vector>

namespace polyopt {

/// Levenshtein distance between `a` and `b`, compared case-insensitively.
int edit_distance(const std::string& a, const std::string& b);

/// Up to `max_count` candidates nearest to `name` (closest first), keeping only those whose
/// distance is small relative to the name's length, so unrelated names are not suggested.
std::vector<std::string> nearest_names(const std::string& name, const std::vector<std::string>& candidates,
                                       std::size_t max_count = 3);

/// " (did you mean 'a', 'b'?)" or "" when nothing is near.
std::string did_you_mean(const std::string& name, const std::vector<std::string>& candidates,
                         std::size_t max_count = 3);

/// " (did you mean 'a', 'b'?)" for suggestions chosen by the caller, in their order; "" for none.
std::string did_you_mean(const std::vector<std::string>& suggestions);

}  // namespace polyopt
