#pragma once
// Which image of a file an input reads, and which of its channels: a part of a multi-part EXR, a
// view of a multi-view one, a layer, channels by name (docs/CONVENTIONS.md, "Input channels").
// The same rules choose the channels of a file of any format, of another entry's result and of a
// Python array, so an input key means one thing whatever it names.
#include <optional>
#include <string>
#include <vector>

#include "kiln/core/error.h"
#include "kiln/io/image.h"

namespace kiln::io {

struct ImageSelection {
  std::optional<int> part_index;      // a part by its index (0 = the first)
  std::string part_name;              // or by its name attribute; neither: the first part
  std::string view;                   // "" = the default view, the first of the part's multiView
  std::string layer;                  // "" = the unlayered channels (or those `channels` names)
  std::vector<std::string> channels;  // by name, within `layer`; empty = the default
  // Every channel of the first part as stored, in presented order, views and all: kiln's own
  // outputs read back (thumbnails, tests). The fields above are then unused.
  bool whole = false;

  static ImageSelection every_channel() {
    ImageSelection s;
    s.whole = true;
    return s;
  }
  bool part_chosen() const { return part_index.has_value() || !part_name.empty(); }
};

// What a refusal of a selection is about: the key that chose it (the baker names that key).
enum class SelectionField { Part, View, Layer, Channels };

// A selection that picks nothing of the image it is applied to (exit 3): the message names what
// the image does have.
class SelectionError : public Error {
 public:
  SelectionError(SelectionField field, const std::string& message)
      : Error(ExitCode::InvalidInput, message), field_(field) {}
  SelectionField field() const { return field_; }

 private:
  SelectionField field_;
};

// The layer of a channel name: all before its last '.' ("" for an unlayered channel); its suffix:
// what follows.
std::string layer_of(const std::string& channel);
std::string suffix_of(const std::string& channel);

// The channels `selection` reads of an image whose channels are `names` (in presented order), in
// the order it reads them: `channels` by name (within `layer`); else, within `layer` (or the
// unlayered channels), R, G, B and A where there are R, G and B, else all of them. `what` names
// the image in messages. Part and view are the reader's (they choose `names`); here a layer or
// channel that is not there is refused with the names that are.
std::vector<std::string> select_channels(const std::vector<std::string>& names, const ImageSelection& selection,
                                         const std::string& what);

// Refuses (SelectionError) a part or view chosen of an image that has one of each (any file but
// an EXR, another entry's result, an array): `what` names it.
void require_single_image(const ImageSelection& selection, const std::string& what);

// The image of `channels` (names of image's, in that order) out of `image`.
Image with_channels(const Image& image, const std::vector<std::string>& channels);

// "a, b, c": the names a message lists.
std::string listed(const std::vector<std::string>& names);

}  // namespace kiln::io
