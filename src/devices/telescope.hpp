// devices/telescope.hpp: the devices of one LVM telescope unit, as a bundle of interfaces.
//
// Who owns the devices depends on where they come from (drivers on a simulator, proxies over a
// bus): the bundle holds shared pointers so a TelescopeUnit can keep them alive. kmirror is null
// on spec, fiber_selector is null everywhere but spec. Cameras are in config order (east, west).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "devices/camera.hpp"
#include "devices/fiber_selector.hpp"
#include "devices/focuser.hpp"
#include "devices/kmirror.hpp"
#include "devices/mount.hpp"
#include "devices/spectrograph.hpp"

namespace lvmagp::devices {

struct TelescopeDevices {
  std::string telescope;  // "sci", "skye", "skyw", "spec"
  std::shared_ptr<Mount> mount;
  std::shared_ptr<Focuser> focuser;
  std::shared_ptr<KMirror> kmirror;               // null without one
  std::shared_ptr<FiberSelector> fiber_selector;  // null without one
  std::vector<std::shared_ptr<Camera>> cameras;
  std::shared_ptr<Spectrograph> spectrograph;  // the IFU's fibre counts; null without one
};

}  // namespace lvmagp::devices
