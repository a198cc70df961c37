#include "kiln/io/selection.h"

#include <strings.h>

#include <algorithm>
#include <cstring>

#include "kiln/core/text.h"

namespace kiln::io {

std::string layer_of(const std::string& channel) {
  const auto dot = channel.find_last_of('.');
  return dot == std::string::npos ? std::string() : channel.substr(0, dot);
}

std::string suffix_of(const std::string& channel) { return channel.substr(channel.find_last_of('.') + 1); }

std::string listed(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += concat(s.empty() ? "" : ", ", n);
  return s;
}

namespace {

std::vector<std::string> layers_of(const std::vector<std::string>& names) {
  std::vector<std::string> layers;
  for (const auto& n : names) {
    const std::string l = layer_of(n);
    if (!l.empty() && std::find(layers.begin(), layers.end(), l) == layers.end()) layers.push_back(l);
  }
  return layers;
}

std::vector<std::string> in_layer(const std::vector<std::string>& names, const std::string& layer) {
  std::vector<std::string> out;
  for (const auto& n : names)
    if (layer_of(n) == layer) out.push_back(n);
  return out;
}

// What an image holds, for the message that refuses a choice: its layers and unlayered channels.
std::string holdings(const std::vector<std::string>& names) {
  const auto layers = layers_of(names);
  const auto plain = in_layer(names, "");
  std::string s;
  if (!plain.empty()) s = concat("its unlayered channels are ", listed(plain));
  if (!layers.empty()) s += concat(s.empty() ? "" : "; ", "its layers are ", listed(layers));
  return s.empty() ? "it has no channels" : s;
}

std::string quoted(const std::string& s) { return concat("\"", s, "\""); }

}  // namespace

std::vector<std::string> select_channels(const std::vector<std::string>& names, const ImageSelection& selection,
                                         const std::string& what) {
  if (selection.whole) return names;
  const std::string& layer = selection.layer;
  if (!layer.empty() && in_layer(names, layer).empty())
    throw SelectionError(SelectionField::Layer,
                         concat(what, " has no layer ", quoted(layer), " (", holdings(names), ")"));
  if (!selection.channels.empty()) {
    std::vector<std::string> out;
    for (const auto& c : selection.channels) {
      const std::string name = layer.empty() ? c : concat(layer, ".", c);
      if (std::find(names.begin(), names.end(), name) == names.end())
        throw SelectionError(SelectionField::Channels,
                             concat(what, " has no channel ", quoted(name), "; its channels are ", listed(names)));
      if (std::find(out.begin(), out.end(), name) != out.end())
        throw SelectionError(SelectionField::Channels, concat("name channel ", quoted(name), " twice"));
      out.push_back(name);
    }
    return out;
  }
  const std::vector<std::string> members = in_layer(names, layer);
  if (members.empty())
    throw SelectionError(SelectionField::Layer,
                         concat(what, " has no unlayered channels to read by default (", holdings(names), ")"));
  // The colour of a layer that has it (R, G, B and its alpha, whatever else it holds: depth, masks);
  // otherwise the layer as it is (Y, a derivative map's dDdu and dDdv, a noise's Y and derivatives).
  auto find = [&](const char* suffix) -> const std::string* {
    for (const auto& m : members)
      if (strcasecmp(suffix_of(m).c_str(), suffix) == 0) return &m;
    return nullptr;
  };
  const std::string *r = find("R"), *g = find("G"), *b = find("B"), *a = find("A");
  if (!(r && g && b)) return members;
  std::vector<std::string> colour = {*r, *g, *b};
  if (a) colour.push_back(*a);
  return colour;
}

void require_single_image(const ImageSelection& selection, const std::string& what) {
  if (selection.part_chosen() && selection.part_index.value_or(-1) != 0)
    throw SelectionError(SelectionField::Part,
                         concat(what,
                                " is not a multi-part EXR file: parts are an EXR's (of a file of another "
                                "format, such as a multi-page TIFF, kiln reads the first image)"));
  if (!selection.view.empty())
    throw SelectionError(SelectionField::View, concat(what, " holds no views (only a multi-view EXR file does)"));
}

Image with_channels(const Image& image, const std::vector<std::string>& channels) {
  if (channels == image.channels) return image;
  std::vector<std::size_t> from;
  for (const auto& c : channels)
    from.push_back(std::size_t(std::find(image.channels.begin(), image.channels.end(), c) - image.channels.begin()));
  Image out;
  out.width = image.width;
  out.height = image.height;
  out.channels = channels;
  out.stored_as = image.stored_as;
  const std::size_t texels = std::size_t(image.width) * image.height, nc = image.channel_count(), k = channels.size();
  out.pixels.resize(texels * k);
  for (std::size_t t = 0; t < texels; ++t)
    for (std::size_t c = 0; c < k; ++c) out.pixels[t * k + c] = image.pixels[t * nc + from[c]];
  return out;
}

}  // namespace kiln::io
