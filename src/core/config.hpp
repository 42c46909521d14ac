// core/config.hpp: YAML configuration mapped 1:1 onto options structs.
//
// A YAML file (yaml-cpp) is parsed once into a ConfigNode tree that remembers, for every value,
// its file, its key path ("telescopes.sci.has_kmirror") and its 1-based line. decode() overloads
// and ConfigReader turn nodes into plain options structs; any library adds
// `Status decode(const ConfigNode&, MyOptions&)` in its own namespace (found by ADL), so core
// never knows the struct. An unknown key, a wrong type or a YAML syntax error is a core::Error
// (kParse) whose message starts "file:line: key.path: ...". Nothing here throws; yaml-cpp's
// exceptions are caught at the parse. Values only, no global state; safe to share between threads.
#pragma once

#include <array>
#include <cstddef>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "core/angle.hpp"
#include "core/result.hpp"
#include "core/site.hpp"

namespace lvmagp::core {

namespace detail {
struct ConfigDocument;
struct ConfigValue;
}  // namespace detail

struct ConfigEntry;

// One value of a parsed YAML document, with where it came from. Cheap to copy (shares the
// document). Map keys are unique (a duplicate key is a parse error) and keep document order.
class ConfigNode {
 public:
  enum class Kind { kNull, kScalar, kSequence, kMap };

  // Parses YAML text; `file` names it in messages. An empty text (or only comments) is a null
  // root, which ConfigReader reads as an empty map: every field keeps its default.
  static Result<ConfigNode> parse(std::string_view text, std::string file);
  // Reads and parses a file; a missing file is kNotFound, an unreadable one kIo.
  static Result<ConfigNode> load(const std::string& path);

  Kind kind() const;
  bool is_null() const { return kind() == Kind::kNull; }
  bool is_scalar() const { return kind() == Kind::kScalar; }
  bool is_sequence() const { return kind() == Kind::kSequence; }
  bool is_map() const { return kind() == Kind::kMap; }

  const std::string& file() const;
  // Dotted key path from the root; "" for the root, "cameras[1]" for a sequence item.
  const std::string& path() const { return path_; }
  // 1-based line of the value in the file; 0 when unknown.
  int line() const;
  // "etc/lvm.yaml:12: telescopes.sci.has_kmirror" ("etc/lvm.yaml:12" at the root).
  std::string location() const;
  // Error{kParse, "<location>: <what>"}.
  Error error(std::string_view what) const;

  // Scalar text as written, without quotes ("" unless is_scalar()).
  const std::string& text() const;
  // True for a quoted scalar ('...' or "..."): a string, never a number or a boolean.
  bool quoted() const;
  // What the value is, for messages: "'yes please'", "a list", "a map", "nothing".
  std::string describe() const;

  // Number of map entries or sequence items (0 for scalars and null).
  std::size_t size() const;
  // The value under `key` of a map; nullopt if absent or if this is not a map.
  std::optional<ConfigNode> get(std::string_view key) const;
  // Map entries in document order (empty unless is_map()).
  std::vector<ConfigEntry> entries() const;
  // Sequence items in order (empty unless is_sequence()).
  std::vector<ConfigNode> items() const;

 private:
  ConfigNode(std::shared_ptr<const detail::ConfigDocument> doc, const detail::ConfigValue* value,
             std::string path);
  std::shared_ptr<const detail::ConfigDocument> doc_;
  const detail::ConfigValue* value_ = nullptr;
  std::string path_;
};

// One `key: value` pair of a map.
struct ConfigEntry {
  std::string key;
  int key_line = 0;  // 1-based line of the key
  ConfigNode value;  // its path is the key's path

  // Error{kParse, "<file>:<key_line>: <path>: <what>"}, for problems with the key itself.
  Error key_error(std::string_view what) const;
};

// decode(node, field): one overload per supported type; each returns an error naming the node's
// file, line and key path when the value has the wrong type, and leaves `out` unspecified then.
Status decode(const ConfigNode& node, double& out);       // a finite number, unquoted
Status decode(const ConfigNode& node, int& out);          // an integer, unquoted
Status decode(const ConfigNode& node, bool& out);         // true/false (YAML 1.2; not yes/no/on)
Status decode(const ConfigNode& node, std::string& out);  // any scalar
Status decode(const ConfigNode& node, Angle& out);        // a number of degrees
// A site: a preset name ("lco", "khao"), or a map {preset, name, latitude_deg, longitude_deg,
// height_m} where the explicit keys override the preset (or the current value of `out`).
Status decode(const ConfigNode& node, Site& out);
// A list replaces the whole vector (defaults are not merged with it).
template <class T>
Status decode(const ConfigNode& node, std::vector<T>& out);
// A map keyed by name merges into `out`: a key already in `out` overrides fields of that entry,
// a new key adds an entry that starts from T{}. null leaves `out` unchanged.
template <class T, class Compare>
Status decode(const ConfigNode& node, std::map<std::string, T, Compare>& out);

// An enum read from a list of names: decode_enum(node, out, kNames) with
// `constexpr std::array<EnumName<E>, N> kNames{{{"east", E::kEast}, ...}}`. A library makes its
// enum readable everywhere by defining `Status decode(const ConfigNode&, E&)` with it.
template <class E>
struct EnumName {
  std::string_view name;
  E value;
};
template <class E>
Status decode_enum(const ConfigNode& node, E& out,
                   std::span<const EnumName<std::type_identity_t<E>>> names);

// Reads a map node into a struct, one field per key, and reports keys that no read asked for.
//
//   Status decode(const ConfigNode& node, FocuserConfig& out) {
//     ConfigReader r(node);
//     r.read("travel_min_dt", out.travel_min_dt).read("travel_max_dt", out.travel_max_dt);
//     return r.finish();
//   }
//
// An absent key leaves the field at its default. After the first failure later reads do
// nothing, and finish() returns that failure. A null node reads as an empty map.
class ConfigReader {
 public:
  explicit ConfigReader(ConfigNode node);

  // Decodes `key` into `field` with the decode() overload for T, if the key is present.
  template <class T>
  ConfigReader& read(std::string_view key, T& field) {
    return read_with(key, [&field](const ConfigNode& n) { return decode(n, field); });
  }
  // As read(), but an absent key is an error.
  template <class T>
  ConfigReader& require(std::string_view key, T& field) {
    if (!error_ && !node_.get(key))
      error_ = node_.error("missing required key '" + std::string(key) + "'");
    return read(key, field);
  }
  // Decodes `key` with fn(const ConfigNode&) -> Status, if the key is present.
  template <class F>
  ConfigReader& read_with(std::string_view key, F&& fn) {
    known_.emplace_back(key);
    if (error_) return *this;
    if (auto child = node_.get(key)) {
      Status s = fn(*child);
      if (!s) error_ = s.error();
    }
    return *this;
  }
  // Whether the map holds `key` (does not mark it as known).
  bool has(std::string_view key) const { return node_.get(key).has_value(); }

  // The first read failure; else an error at the first key no read asked about ("unknown key
  // (known keys: a, b)"); else ok.
  Status finish() const;

 private:
  ConfigNode node_;
  std::vector<std::string> known_;
  std::optional<Error> error_;
};

// ---------------------------------------------------------------------------------------------
// The observatory: site, telescopes and the paper's thresholds, with LVM-at-LCO defaults.
// Keys are the field names; docs/configuration.md and etc/lvm.yaml list every key. A top-level
// `sim:` key belongs to the simulator, the instrument as built (sim/world_config.hpp,
// docs/simulation.md): parse_observatory_config accepts it and ignores what it holds, so the
// guider never reads it, and to_yaml does not write it.

// A focuser, in lvmtan DT units (DT = 0.002 * (steps + 20000), lvmtan TRANS.DT; reference
// lvm-software.md §4.2).
struct FocuserConfig {
  // Lower travel limit. Default -2: the PI M-413.12S stage's -21000 steps in DT.
  double travel_min_dt = -2.0;
  // Upper travel limit. Default 82: +21000 steps in DT.
  double travel_max_dt = 82.0;
  // Position after homing. Default 40 (the LVM focusers home at 40 DT, lvmgort troubleshooting;
  // usable focus is about 35-45 DT).
  double home_dt = 40.0;

  // Errors name the field under `path` ("telescopes.sci.focuser"), its value and the rule.
  Status validate(std::string_view path) const;
  bool operator==(const FocuserConfig&) const = default;
};

// One named hole of a fiber selector wheel ("P1-1"), at a motor step count.
struct FiberPosition {
  std::string name;
  int steps = 0;
  bool operator==(const FiberPosition&) const = default;
};

// The 24 holes P1-1 ... P2-12 of LVM's wheel, in lvmtan's order (lvm.spec.fibsel-dev.conf, gort
// telescopes.mask_positions; reference/lvm-software.md §4.2).
std::vector<FiberPosition> lvm_fiber_positions();

// A fiber selector wheel (lvmtan, a PI rotation stage) as built: where its named holes are.
// lvmtan's status reports steps only, so whoever drives the wheel needs this table to name them.
struct FiberSelectorConfig {
  // Motor steps per turn of the wheel (lvmtan FULLTURN), > 0. Default 17939.
  int full_turn_steps = 17939;
  // The named holes in listing order. YAML: a map `positions: {P1-1: 1650, P1-2: 215, ...}` in
  // that order, which replaces the whole table. At least one; names unique, non-empty and
  // without white space (moveToNamedPosition NAME); steps unique, in [0, full_turn_steps).
  // Default: lvm_fiber_positions().
  std::vector<FiberPosition> positions = lvm_fiber_positions();

  // Errors name the field under `path` ("telescopes.spec.fiber_selector"), its value and the rule.
  Status validate(std::string_view path) const;
  // The hole called `name`; nullptr if there is none.
  const FiberPosition* find(std::string_view name) const;
  // The hole within half a step of `steps` (taken round the wheel); nullptr if there is none.
  const FiberPosition* at_steps(double steps) const;
  // The hole names in order, "P1-1, P1-2, ...", for messages.
  std::string names() const;
  bool operator==(const FiberSelectorConfig&) const = default;
};

// Where a guide camera sits on the full frame (optics::CameraPlacement's numbers): its FITS
// pixels turned by rotation_deg counter-clockwise about lvmguider's pivot, FITS (801, 551), then
// shifted by (shift_x_px, shift_z_px) full-frame pixels; its chip width_px x height_px.
struct CameraPlacementConfig {
  double rotation_deg = 0.0;  // finite
  double shift_x_px = 0.0;    // finite
  double shift_z_px = 0.0;    // finite
  int width_px = 1600;        // >= 16
  int height_px = 1100;       // >= 16
  Status validate(std::string_view path) const;
  bool operator==(const CameraPlacementConfig&) const = default;
};

// One telescope unit (siderostat + refractor + focuser + optional K-mirror/fiber selector).
struct TelescopeConfig {
  // A K-mirror derotator follows the field (lvm.<tel>.km). Default true; LVM's spec has none.
  bool has_kmirror = true;
  // A fiber selector (lvm.spec.fibsel). Default false; true on LVM's spec.
  bool has_fiber_selector = false;
  // Guide camera names, each an lvm.<tel>.agcam device ("east", "west"). Default empty: a
  // telescope needs at least one, so a misspelt telescope name fails validate().
  std::vector<std::string> cameras;
  FocuserConfig focuser;
  // The fiber selector's wheel; read (and validated) on every telescope, used only with
  // has_fiber_selector. Default: the LVM wheel.
  FiberSelectorConfig fiber_selector;
  // Where the IFU's central fibre is on the full frame, FITS px (x, z): where acquisition and
  // guiding put the target. Default (2501, 1001), the design centre (lvmgort (2500, 1000)); an
  // IFU registration (`lvmagp calibrate-ifu`) measures it. Inside the 5000 x 2000 frame.
  std::array<double, 2> ifu_pixel{2501.0, 1001.0};
  // Where each guide camera sits on the full frame, by camera name (each one of `cameras`). A
  // camera not listed takes LVM's measured placement (lvmguider's transformations.py, known for
  // sci, skye, skyw: east, west and spec: east), so a telescope that is not LVM's lists every
  // camera here. Default empty.
  std::map<std::string, CameraPlacementConfig, std::less<>> camera_placements;
  // The guide cameras' pixel scale, arcsec/px, > 0: the plate solver's scale hint (+-10 %) and
  // autofocus's when a frame header has neither PIXSCALE nor SCALE. Default 1.009 (LVM's 9 um
  // pixels at f = 1839.8 mm).
  double plate_scale_arcsec_per_px = 1.009;

  Status validate(std::string_view path) const;
  bool operator==(const TelescopeConfig&) const = default;
};

// The paper's thresholds (Sec. 3, acquisition and guiding), as named values.
struct ThresholdsConfig {
  // Stars whose peak pixel exceeds this are not used (paper Sec. 3.2: 60,000 ADU).
  double saturation_adu = 60000.0;
  // Stars closer than this to the image edge are not used (paper: 20 pixels).
  double edge_margin_px = 20.0;
  // A star with a neighbour closer than this many FWHMs is not isolated (paper: five FWHMs).
  double isolation_fwhm = 5.0;
  // Guide stars selected per camera (paper: the three most appropriate stars).
  int guide_star_count = 3;
  // Side of the square region searched for a registered star in the next frame (paper: 30x30).
  int search_box_px = 30;
  // A re-found star whose flux differs from its registered flux by more than this fraction is
  // not the same star and the frame is discarded (paper: 30 %).
  double max_flux_change_fraction = 0.30;
  // Field offsets below this are not corrected (paper: 0.3 pixels).
  double min_correction_px = 0.3;
  // Acquisition iterates until the pointing offset is below this (paper: 1 arcsecond).
  double acquisition_tolerance_arcsec = 1.0;

  Status validate(std::string_view path) const;
  bool operator==(const ThresholdsConfig&) const = default;
};

struct ObservatoryConfig {
  // Default: LCO as PWI4 at LVM (core/site.hpp).
  Site site = lco();
  // Keyed by telescope name, which is also the actor name part (lvm.<name>.pwi). Defaults:
  // sci, skye, skyw (K-mirror, cameras east+west) and spec (fiber selector, camera east).
  std::map<std::string, TelescopeConfig, std::less<>> telescopes;
  ThresholdsConfig thresholds;
  // The plate solver's catalogs, tried in order (astrometry/catalog_spec.hpp's spec strings:
  // "tycho2", a Gaia export file, a HEALPix directory, "index:DIR"): a deep catalog first, the
  // shallow one it falls back to after. Never empty; the default is Tycho-2 alone.
  std::vector<std::string> catalogs{"tycho2"};
  // Root of the guide frames lvm.<tel>.agcam writes, <root>/<SJD>/lvm.<tel>.agcam.<camera>_
  // <seqno:08d>.fits. Not empty. Default /data/agcam, lvmcam's dirname (etc/lvm.<tel>.agcam.yml);
  // where it cannot be written the actor falls back to a user directory with a warning
  // (instruments/agcam_actor.hpp).
  std::string agcam_data_dir = "/data/agcam";

  // Checks every field; an error names its key path, value and rule.
  Status validate() const;
  bool operator==(const ObservatoryConfig& o) const;
};

// LVM at LCO.
ObservatoryConfig default_observatory_config();
// Parses YAML text over the defaults: the text may override any subset of keys. `name` is the
// file name used in messages. The result is validated.
Result<ObservatoryConfig> parse_observatory_config(std::string_view text, std::string_view name);
// As parse_observatory_config, reading the file at `path`.
Result<ObservatoryConfig> load_observatory_config(const std::string& path);
// load_observatory_config(path), or the defaults when `path` is empty (a --config not given).
Result<ObservatoryConfig> load_observatory_config_or_default(const std::string& path);
// YAML that sets every key of `config` (parse_observatory_config of it gives `config` back).
std::string to_yaml(const ObservatoryConfig& config);

Status decode(const ConfigNode& node, FocuserConfig& out);
Status decode(const ConfigNode& node, FiberSelectorConfig& out);
Status decode(const ConfigNode& node, TelescopeConfig& out);
Status decode(const ConfigNode& node, ThresholdsConfig& out);
Status decode(const ConfigNode& node, ObservatoryConfig& out);

// ---------------------------------------------------------------------------------------------
// Template definitions.

namespace detail {
std::string join_names(const std::vector<std::string>& names);
}

template <class T>
Status decode(const ConfigNode& node, std::vector<T>& out) {
  if (!node.is_sequence())
    return tl::unexpected(node.error("expected a list, got " + node.describe()));
  std::vector<T> values;
  values.reserve(node.size());
  for (const ConfigNode& item : node.items()) {
    T value{};
    if (Status s = decode(item, value); !s) return s;
    values.push_back(std::move(value));
  }
  out = std::move(values);
  return ok();
}

template <class T, class Compare>
Status decode(const ConfigNode& node, std::map<std::string, T, Compare>& out) {
  if (node.is_null()) return ok();
  if (!node.is_map()) return tl::unexpected(node.error("expected a map, got " + node.describe()));
  for (const ConfigEntry& entry : node.entries()) {
    auto it = out.try_emplace(entry.key).first;
    if (Status s = decode(entry.value, it->second); !s) return s;
  }
  return ok();
}

template <class E>
Status decode_enum(const ConfigNode& node, E& out,
                   std::span<const EnumName<std::type_identity_t<E>>> names) {
  std::vector<std::string> all;
  for (const auto& n : names) {
    if (node.is_scalar() && node.text() == n.name) {
      out = n.value;
      return ok();
    }
    all.emplace_back(n.name);
  }
  return tl::unexpected(
      node.error("expected one of " + detail::join_names(all) + ", got " + node.describe()));
}

}  // namespace lvmagp::core
