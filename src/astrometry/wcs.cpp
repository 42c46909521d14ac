#include "astrometry/wcs.hpp"

#include <wcslib/wcs.h>
#include <wcslib/wcshdr.h>

#include <cassert>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <string>
#include <utility>

#include "image/fits.hpp"

namespace lvmagp::astrometry {

namespace {

using core::ErrorCode;

// Owns one wcsprm: wcsfree'd and deleted on every path.
struct WcsprmDeleter {
  void operator()(wcsprm* w) const noexcept {
    wcsfree(w);
    delete w;
  }
};
using WcsprmPtr = std::unique_ptr<wcsprm, WcsprmDeleter>;

// A deep copy of src (parameters, distortions and all), set up for transforms.
core::Result<WcsprmPtr> copy_and_set(const wcsprm& src) {
  WcsprmPtr dst(new wcsprm{});
  dst->flag = -1;  // wcslib: -1 on first initialisation, so nothing is freed
  if (int status = wcssub(1, &src, nullptr, nullptr, dst.get()); status != 0) {
    return core::fail(ErrorCode::kInternal,
                      std::string("wcslib wcssub failed: ") + wcs_errmsg[status]);
  }
  if (int status = wcsset(dst.get()); status != 0) {
    return core::fail(ErrorCode::kInvalidArgument,
                      std::string("WCS header is not usable: ") + wcs_errmsg[status]);
  }
  return dst;
}

bool finite(std::initializer_list<double> values) {
  for (double v : values) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

std::string num(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.10g", v);
  return text;
}

std::string sip_key(const char* prefix, int p, int q) {
  return std::string(prefix) + "_" + std::to_string(p) + "_" + std::to_string(q);
}

core::Status validate_matrix(const std::vector<std::vector<double>>& m, int order,
                             const char* name) {
  const auto n = static_cast<std::size_t>(order + 1);
  bool ok = m.size() == n;
  for (const auto& row : m) ok = ok && row.size() == n;
  if (!ok) {
    return core::fail(ErrorCode::kInvalidArgument,
                      std::string("Sip.") + name + " must be " + std::to_string(n) + " x " +
                          std::to_string(n) + " for order " + std::to_string(order));
  }
  for (const auto& row : m) {
    for (double v : row) {
      if (!std::isfinite(v)) {
        return core::fail(ErrorCode::kInvalidArgument,
                          std::string("Sip.") + name + " holds a non-finite coefficient");
      }
    }
  }
  return core::ok();
}

core::Status validate(const TanParameters& p, const std::optional<Sip>& sip) {
  if (!finite({p.crval_ra_deg, p.crval_dec_deg, p.crpix_x, p.crpix_y, p.cd[0], p.cd[1], p.cd[2],
               p.cd[3]})) {
    return core::fail(ErrorCode::kInvalidArgument, "TanParameters hold a non-finite value");
  }
  if (std::abs(p.crval_dec_deg) > 90.0) {
    return core::fail(
        ErrorCode::kInvalidArgument,
        "TanParameters.crval_dec_deg = " + num(p.crval_dec_deg) + " is outside [-90, 90]");
  }
  const double det = p.cd[0] * p.cd[3] - p.cd[1] * p.cd[2];
  if (det == 0.0) {
    return core::fail(ErrorCode::kInvalidArgument, "TanParameters.cd is singular (det = 0)");
  }
  if (sip) {
    if (sip->order < 2 || sip->order > 9) {
      return core::fail(ErrorCode::kInvalidArgument,
                        "Sip.order = " + std::to_string(sip->order) + " is outside [2, 9]");
    }
    if (auto st = validate_matrix(sip->a, sip->order, "a"); !st) return st;
    if (auto st = validate_matrix(sip->b, sip->order, "b"); !st) return st;
    if (sip->inverse_order != 0) {
      if (sip->inverse_order < 1 || sip->inverse_order > 9) {
        return core::fail(ErrorCode::kInvalidArgument,
                          "Sip.inverse_order = " + std::to_string(sip->inverse_order) +
                              " is outside [1, 9] (or 0 for none)");
      }
      if (auto st = validate_matrix(sip->ap, sip->inverse_order, "ap"); !st) return st;
      if (auto st = validate_matrix(sip->bp, sip->inverse_order, "bp"); !st) return st;
    }
  }
  return core::ok();
}

// Removes every card a celestial WCS may be written with, so that to_header leaves exactly one
// consistent description.
void erase_wcs_cards(image::Header& header) {
  for (const char* key :
       {"WCSAXES", "CTYPE1",  "CTYPE2",   "CUNIT1",   "CUNIT2", "CRVAL1",  "CRVAL2",  "CRPIX1",
        "CRPIX2",  "CD1_1",   "CD1_2",    "CD2_1",    "CD2_2",  "PC1_1",   "PC1_2",   "PC2_1",
        "PC2_2",   "CDELT1",  "CDELT2",   "CROTA1",   "CROTA2", "LONPOLE", "LATPOLE", "RADESYS",
        "A_ORDER", "B_ORDER", "AP_ORDER", "BP_ORDER", "A_DMAX", "B_DMAX"}) {
    header.erase(key);
  }
  for (const char* prefix : {"A", "B", "AP", "BP"}) {
    for (int p = 0; p <= 9; ++p) {
      for (int q = 0; p + q <= 9; ++q) header.erase(sip_key(prefix, p, q));
    }
  }
}

void write_polynomial(image::Header& header, const char* prefix, int order,
                      const std::vector<std::vector<double>>& m) {
  header.set(std::string(prefix) + "_ORDER", order);
  for (int p = 0; p <= order; ++p) {
    for (int q = 0; p + q <= order; ++q) {
      if (m[p][q] != 0.0) header.set(sip_key(prefix, p, q), m[p][q]);
    }
  }
}

void write_wcs_cards(image::Header& header, const TanParameters& p, const std::optional<Sip>& sip) {
  erase_wcs_cards(header);
  const bool has_sip = sip.has_value();
  header.set("WCSAXES", 2, "number of WCS axes");
  header.set("CTYPE1", has_sip ? "RA---TAN-SIP" : "RA---TAN", "gnomonic projection");
  header.set("CTYPE2", has_sip ? "DEC--TAN-SIP" : "DEC--TAN", "gnomonic projection");
  header.set("CUNIT1", "deg");
  header.set("CUNIT2", "deg");
  header.set("CRVAL1", p.crval_ra_deg, "[deg] RA of the reference pixel");
  header.set("CRVAL2", p.crval_dec_deg, "[deg] Dec of the reference pixel");
  header.set("CRPIX1", p.crpix_x, "reference pixel (FITS, first pixel centre = 1)");
  header.set("CRPIX2", p.crpix_y, "reference pixel (FITS, first pixel centre = 1)");
  header.set("CD1_1", p.cd[0], "[deg/px]");
  header.set("CD1_2", p.cd[1], "[deg/px]");
  header.set("CD2_1", p.cd[2], "[deg/px]");
  header.set("CD2_2", p.cd[3], "[deg/px]");
  // Explicit, so that the transform does not change at CRVAL2 = 90 (where the FITS default
  // becomes 0) and position_angle() stays the angle of the CD matrix.
  header.set("LONPOLE", 180.0, "[deg] native longitude of the celestial pole");
  header.set("RADESYS", "ICRS");
  if (has_sip) {
    write_polynomial(header, "A", sip->order, sip->a);
    write_polynomial(header, "B", sip->order, sip->b);
    if (sip->inverse_order > 0) {
      write_polynomial(header, "AP", sip->inverse_order, sip->ap);
      write_polynomial(header, "BP", sip->inverse_order, sip->bp);
    }
  }
}

core::Result<std::vector<std::vector<double>>> read_polynomial(const image::Header& header,
                                                               const char* prefix, int order) {
  std::vector<std::vector<double>> m(order + 1, std::vector<double>(order + 1, 0.0));
  for (int p = 0; p <= order; ++p) {
    for (int q = 0; p + q <= order; ++q) {
      const std::string key = sip_key(prefix, p, q);
      if (!header.contains(key)) continue;
      auto v = header.get_double(key);
      if (!v) return tl::unexpected(v.error());
      m[p][q] = *v;
    }
  }
  return m;
}

core::Result<int> read_order(const image::Header& header, const char* key) {
  auto order = header.get_int(key);
  if (!order) return tl::unexpected(order.error());
  if (*order < 1 || *order > 9) {
    return core::fail(
        ErrorCode::kInvalidArgument,
        std::string("WCS header: ") + key + " = " + std::to_string(*order) + " is outside [1, 9]");
  }
  return static_cast<int>(*order);
}

// The SIP coefficients of a header whose CTYPE ends in -SIP (wcslib reads them too; this copy
// is for Wcs::sip()).
core::Result<Sip> read_sip(const image::Header& header) {
  Sip sip;
  auto a_order = read_order(header, "A_ORDER");
  if (!a_order) return tl::unexpected(a_order.error());
  auto b_order = header.contains("B_ORDER") ? read_order(header, "B_ORDER") : a_order;
  if (!b_order) return tl::unexpected(b_order.error());
  sip.order = std::max(*a_order, *b_order);
  auto a = read_polynomial(header, "A", *a_order);
  auto b = read_polynomial(header, "B", *b_order);
  if (!a) return tl::unexpected(a.error());
  if (!b) return tl::unexpected(b.error());
  sip.a = std::move(*a);
  sip.b = std::move(*b);
  sip.a.resize(sip.order + 1);
  sip.b.resize(sip.order + 1);
  for (auto* m : {&sip.a, &sip.b}) {
    for (auto& row : *m) row.resize(sip.order + 1, 0.0);
  }
  if (header.contains("AP_ORDER")) {
    auto ap_order = read_order(header, "AP_ORDER");
    if (!ap_order) return tl::unexpected(ap_order.error());
    auto bp_order = header.contains("BP_ORDER") ? read_order(header, "BP_ORDER") : ap_order;
    if (!bp_order) return tl::unexpected(bp_order.error());
    sip.inverse_order = std::max(*ap_order, *bp_order);
    auto ap = read_polynomial(header, "AP", sip.inverse_order);
    auto bp = read_polynomial(header, "BP", sip.inverse_order);
    if (!ap) return tl::unexpected(ap.error());
    if (!bp) return tl::unexpected(bp.error());
    sip.ap = std::move(*ap);
    sip.bp = std::move(*bp);
  }
  return sip;
}

std::string trimmed(const char* text) {
  std::string s(text);
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

}  // namespace

struct Wcs::Impl {
  WcsprmPtr wcs;  // set up (wcsset done) at construction; only transforms touch it afterwards
  TanParameters tan;
  std::optional<Sip> sip;
  // wcsp2s/wcss2p write scratch arrays inside the wcsprm (linprm::tmpcrd and disprm::tmpmem
  // when a SIP distortion is present), so each transform holds this lock. Measured on the
  // development machine (-O2, 2026-12): one pixel_to_sky takes 0.65 us (TAN) / 0.8 us (TAN-SIP);
  // a per-call deep copy (wcssub + wcsset) would add 12 us / 24 us, an uncontended lock adds
  // 0.004 us. Hence the lock; threads that need throughput on one WCS copy it once each.
  mutable std::mutex mutex;
};

Wcs::Wcs() {
  // A placeholder: 1 arcsec/px, parity +1, PA 0 at RA = Dec = 0 with CRPIX (1, 1).
  TanParameters p;
  p.crpix_x = 1.0;
  p.crpix_y = 1.0;
  p.cd = {-1.0 / 3600.0, 0.0, 0.0, 1.0 / 3600.0};
  auto made = tan(p);
  assert(made);
  impl_ = std::move(made->impl_);
}

Wcs::Wcs(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Wcs::~Wcs() = default;
Wcs::Wcs(Wcs&&) noexcept = default;
Wcs& Wcs::operator=(Wcs&&) noexcept = default;

Wcs::Wcs(const Wcs& other) {
  assert(other.impl_);
  std::lock_guard lock(other.impl_->mutex);
  auto copy = copy_and_set(*other.impl_->wcs);
  assert(copy);  // the source was set up from the same parameters
  impl_ = std::make_unique<Impl>();
  impl_->wcs = std::move(*copy);
  impl_->tan = other.impl_->tan;
  impl_->sip = other.impl_->sip;
}

Wcs& Wcs::operator=(const Wcs& other) {
  if (this != &other) {
    Wcs copy(other);
    *this = std::move(copy);
  }
  return *this;
}

core::Result<Wcs> Wcs::tan(const TanParameters& params, const std::optional<Sip>& sip) {
  if (auto st = validate(params, sip); !st) return tl::unexpected(st.error());
  image::Header header;
  write_wcs_cards(header, params, sip);
  return from_header(header);
}

core::Result<Wcs> Wcs::from_pointing(core::SkyPosition centre, double crpix_x, double crpix_y,
                                     double scale_arcsec_per_px, core::Angle pa, int parity) {
  if (!(scale_arcsec_per_px > 0.0) || !std::isfinite(scale_arcsec_per_px)) {
    return core::fail(
        ErrorCode::kInvalidArgument,
        "scale_arcsec_per_px = " + num(scale_arcsec_per_px) + " must be a finite number > 0");
  }
  if (parity != 1 && parity != -1) {
    return core::fail(ErrorCode::kInvalidArgument,
                      "parity = " + std::to_string(parity) + " must be +1 or -1");
  }
  if (!finite({pa.rad()})) {
    return core::fail(ErrorCode::kInvalidArgument, "pa is not finite");
  }
  // +y points to PA (east of north): d(xi, eta)/dy = s (sin PA, cos PA). +x is +y turned by
  // -90 deg on the sky as seen (east left of north) for parity +1, by +90 deg for -1.
  const double s = scale_arcsec_per_px / 3600.0;
  const double sin_pa = pa.sin();
  const double cos_pa = pa.cos();
  TanParameters p;
  p.crval_ra_deg = centre.ra.wrap_0_360().deg();
  p.crval_dec_deg = centre.dec.deg();
  p.crpix_x = crpix_x;
  p.crpix_y = crpix_y;
  p.cd = {-parity * s * cos_pa, s * sin_pa, parity * s * sin_pa, s * cos_pa};
  return tan(p);
}

void Wcs::to_header(image::Header& header) const {
  write_wcs_cards(header, impl_->tan, impl_->sip);
}

core::Result<core::SkyPosition> Wcs::pixel_to_sky(double x, double y) const {
  if (!finite({x, y})) {
    return core::fail(ErrorCode::kInvalidArgument,
                      "pixel (" + num(x) + ", " + num(y) + ") is not finite");
  }
  const double pixel[2] = {x, y};  // wcslib's pixel coordinates are FITS' (1-based) already
  double intermediate[2], phi = 0.0, theta = 0.0, world[2];
  int stat[1] = {0};
  int status = 0;
  {
    std::lock_guard lock(impl_->mutex);
    status = wcsp2s(impl_->wcs.get(), 1, 2, pixel, intermediate, &phi, &theta, world, stat);
  }
  if (status != 0) {
    return core::fail(ErrorCode::kOutOfRange, "pixel (" + num(x) + ", " + num(y) +
                                                  ") has no sky position: " + wcs_errmsg[status]);
  }
  return core::SkyPosition{core::Angle::from_deg(world[0]).wrap_0_360(),
                           core::Angle::from_deg(world[1])};
}

core::Result<std::array<double, 2>> Wcs::sky_to_pixel(core::SkyPosition sky) const {
  const double ra = sky.ra.deg();
  const double dec = sky.dec.deg();
  if (!finite({ra, dec}) || std::abs(dec) > 90.0) {
    return core::fail(ErrorCode::kInvalidArgument,
                      "sky position (" + num(ra) + ", " + num(dec) + ") deg is not valid");
  }
  const double world[2] = {ra, dec};
  double intermediate[2], phi = 0.0, theta = 0.0, pixel[2];
  int stat[1] = {0};
  int status = 0;
  {
    std::lock_guard lock(impl_->mutex);
    status = wcss2p(impl_->wcs.get(), 1, 2, world, &phi, &theta, intermediate, pixel, stat);
  }
  if (status != 0) {
    // A TAN projection covers only the hemisphere around its tangent point.
    return core::fail(ErrorCode::kOutOfRange, "sky position (" + num(ra) + ", " + num(dec) +
                                                  ") deg has no pixel: " + wcs_errmsg[status]);
  }
  return std::array<double, 2>{pixel[0], pixel[1]};
}

const TanParameters& Wcs::tan_parameters() const {
  return impl_->tan;
}
const std::optional<Sip>& Wcs::sip() const {
  return impl_->sip;
}

double Wcs::scale_arcsec_per_px() const {
  const auto& cd = impl_->tan.cd;
  return std::sqrt(std::abs(cd[0] * cd[3] - cd[1] * cd[2])) * 3600.0;
}

core::Angle Wcs::position_angle() const {
  // d(xi, eta)/dy = (CD1_2, CD2_2); xi is east and eta north at the reference pixel (LONPOLE
  // 180, enforced by from_header).
  const auto& cd = impl_->tan.cd;
  return core::Angle::from_rad(std::atan2(cd[1], cd[3])).wrap_0_360();
}

int Wcs::parity() const {
  const auto& cd = impl_->tan.cd;
  return cd[0] * cd[3] - cd[1] * cd[2] < 0.0 ? 1 : -1;
}

namespace {

// wcspih's result array, freed on every path.
struct WcsArray {
  int n = 0;
  wcsprm* wcs = nullptr;
  ~WcsArray() {
    if (wcs) wcsvfree(&n, &wcs);
  }
};

core::Error header_error(const std::string& what) {
  return core::Error{ErrorCode::kInvalidArgument, "WCS header: " + what};
}

}  // namespace

// Reads the cards through wcslib's own header parser (wcspih) on their 80-character records.
core::Result<Wcs> Wcs::from_header(const image::Header& header) {
  auto records = image::format_fits_records(header);
  if (!records) return tl::unexpected(records.error());
  WcsArray parsed;
  int rejected = 0;
  const int nkeyrec = static_cast<int>(records->size() / 80);
  const int status =
      wcspih(records->data(), nkeyrec, WCSHDR_all, 0, &rejected, &parsed.n, &parsed.wcs);
  if (status != 0) {
    return core::fail(ErrorCode::kInternal,
                      std::string("wcslib wcspih failed: ") + wcshdr_errmsg[status]);
  }
  const wcsprm* primary = nullptr;
  for (int i = 0; i < parsed.n; ++i) {
    if (parsed.wcs[i].alt[0] == ' ' || parsed.wcs[i].alt[0] == '\0') primary = &parsed.wcs[i];
  }
  if (!primary) {
    return core::fail(ErrorCode::kNotFound,
                      "WCS header: no primary world coordinate system (no CTYPEi/CRVALi cards)");
  }
  auto wcs = copy_and_set(*primary);
  if (!wcs) return tl::unexpected(wcs.error());
  wcsprm& w = **wcs;
  if (w.naxis != 2) {
    return tl::unexpected(
        header_error("has " + std::to_string(w.naxis) + " WCS axes; a 2-D image needs 2"));
  }
  const std::string ctype1 = trimmed(w.ctype[0]);
  const std::string ctype2 = trimmed(w.ctype[1]);
  if (w.lng != 0 || w.lat != 1 || ctype1.rfind("RA---TAN", 0) != 0 ||
      ctype2.rfind("DEC--TAN", 0) != 0) {
    return tl::unexpected(header_error("CTYPE1 = '" + ctype1 + "', CTYPE2 = '" + ctype2 +
                                       "'; expected 'RA---TAN' and 'DEC--TAN' (or -SIP)"));
  }
  if (std::strncmp(w.cel.prj.code, "TAN", 3) != 0) {
    return tl::unexpected(
        header_error(std::string("projection ") + w.cel.prj.code + " is not TAN"));
  }
  if (std::abs(w.cel.ref[2] - 180.0) > 1e-9) {
    return tl::unexpected(
        header_error("LONPOLE = " + num(w.cel.ref[2]) +
                     " deg; only 180 (the default below the pole) is supported, as "
                     "position_angle() assumes +eta is north at the reference pixel"));
  }

  auto impl = std::make_unique<Wcs::Impl>();
  impl->tan.crval_ra_deg = w.crval[0];
  impl->tan.crval_dec_deg = w.crval[1];
  impl->tan.crpix_x = w.crpix[0];
  impl->tan.crpix_y = w.crpix[1];
  // linprm::piximg = diag(CDELT) * PC (or CD, or CROTA2 turned into PC by wcsset).
  for (int i = 0; i < 4; ++i) impl->tan.cd[i] = w.lin.piximg[i];
  const auto& cd = impl->tan.cd;
  if (!(std::abs(cd[0] * cd[3] - cd[1] * cd[2]) > 0.0)) {
    return tl::unexpected(header_error("the CD (or CDELT x PC) matrix is singular"));
  }

  const bool has_sip =
      ctype1.ends_with("-SIP") || header.get_string("CTYPE1").value_or("").ends_with("-SIP");
  if (has_sip) {
    if (!w.lin.dispre) {
      return tl::unexpected(header_error("CTYPE ends in -SIP but wcslib found no SIP distortion"));
    }
    auto sip = read_sip(header);
    if (!sip) return tl::unexpected(header_error(sip.error().message));
    impl->sip = std::move(*sip);
  }
  impl->wcs = std::move(*wcs);
  return Wcs(std::move(impl));
}

}  // namespace lvmagp::astrometry
