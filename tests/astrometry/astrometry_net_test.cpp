// The astrometry.net backend and the index builder against Debian's astrometry.net: a 1-deg patch
// index built from the shared catalog (and reused from the cache), star lists projected through a
// known true WCS (solver_test_util.hpp, wcslib) solved by solve-field, the missing-program error,
// the time limit, the process runner and bad input.
#include "astrometry/astrometry_net.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include "astrometry/index_builder.hpp"
#include "solver_test_util.hpp"

namespace lvmagp::astrometry {
namespace {

namespace fs = std::filesystem;
using core::Angle;
using core::ErrorCode;
using testing::FrameSpec;
using testing::make_frame;
using testing::offset_position;
using testing::separation_arcsec;

// The test field: RA 201, Dec -43 (Galactic latitude ~ +19 deg, ~600 catalog stars brighter than
// 15.5 per frame: neither the sparse pole nor the crowded plane).
constexpr double kFieldRa = 201.0;
constexpr double kFieldDec = -43.0;

bool have_astrometry_net() {
  return find_program("solve-field", std::nullopt, "astrometry.net") &&
         find_program("build-astrometry-index", std::nullopt, "astrometry.net");
}

std::string make_temp_dir(const std::string& stem) {
  std::string tmpl = (fs::temp_directory_path() / (stem + "-XXXXXX")).string();
  if (::mkdtemp(tmpl.data()) == nullptr) return {};
  return tmpl;
}

double angle_diff_deg(double a, double b) {
  return std::abs(std::remainder(a - b, 360.0));
}

class AstrometryNetTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    catalog_ = new std::shared_ptr<const Catalog>(testing::test_catalog());
    cache_dir_ = new std::string(make_temp_dir("lvmagp-anet-test"));
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    if (cache_dir_ && !cache_dir_->empty()) fs::remove_all(*cache_dir_, ec);
    delete cache_dir_;
    delete catalog_;
  }
  void SetUp() override {
    if (!have_astrometry_net()) GTEST_SKIP() << "Debian's astrometry.net is not installed";
    ASSERT_NE(*catalog_, nullptr);
    ASSERT_FALSE(cache_dir_->empty());
  }
  // Options of a fast test: 1-deg patches in the suite's cache, a 0.5-deg search radius.
  static AstrometryNetOptions backend_options() {
    AstrometryNetOptions o;
    o.index.cache_dir = *cache_dir_;
    o.index.patch_radius_deg = 1.0;
    o.keep_work_dir = std::getenv("LVMAGP_KEEP") != nullptr;
    return o;
  }
  static SolveOptions solve_options(core::SkyPosition hint) {
    SolveOptions o;
    o.hint = hint;
    o.search_radius_deg = 0.5;
    return o;
  }
  static const Catalog& catalog() { return **catalog_; }
  static std::shared_ptr<const Catalog>* catalog_;
  static std::string* cache_dir_;
};
std::shared_ptr<const Catalog>* AstrometryNetTest::catalog_ = nullptr;
std::string* AstrometryNetTest::cache_dir_ = nullptr;

TEST(AstrometryNetOptionsTest, DefaultsAreValid) {
  EXPECT_TRUE(AstrometryNetOptions{}.validate());
  EXPECT_TRUE(IndexBuildOptions{}.validate());
  EXPECT_EQ(IndexBuildOptions{}.patch_radius_deg, 2.0);
  EXPECT_EQ(IndexBuildOptions{}.scales, (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7}));
}

TEST(AstrometryNetOptionsTest, BadOptionsNameTheField) {
  AstrometryNetOptions o;
  o.time_limit_s = 0.0;
  auto v = o.validate();
  ASSERT_FALSE(v);
  EXPECT_NE(v.error().message.find("time_limit_s 0"), std::string::npos) << v.error().message;
  o = {};
  o.index.scales = {0, 3, 3};
  v = o.validate();
  ASSERT_FALSE(v);
  EXPECT_NE(v.error().message.find("index.scales[1] = 3 is repeated"), std::string::npos)
      << v.error().message;
  IndexBuildOptions i;
  i.patch_radius_deg = -1.0;
  EXPECT_FALSE(i.validate());
  i = {};
  i.all_sky_tile_nside = 3;
  auto vi = i.validate();
  ASSERT_FALSE(vi);
  EXPECT_NE(vi.error().message.find("all_sky_tile_nside 3"), std::string::npos);
}

TEST(RunProgramTest, ArgumentsArriveVerbatimAndExitCodesPropagate) {
  const std::string dir = make_temp_dir("lvmagp-run-test");
  ASSERT_FALSE(dir.empty());
  ProgramOptions po;
  po.log_path = dir + "/echo.log";
  po.time_limit_s = 10.0;
  auto echo = find_program("echo", std::nullopt, "coreutils");
  ASSERT_TRUE(echo) << echo.error().brief();
  // No shell: spaces, quotes and $ reach the program as they are.
  auto r = run_program({*echo, "a b", "$HOME", "'q'"}, po);
  ASSERT_TRUE(r) << r.error().brief();
  EXPECT_EQ(r->exit_code, 0);
  EXPECT_FALSE(r->timed_out);
  EXPECT_EQ(r->output, "a b $HOME 'q'\n");
  auto f = find_program("false", std::nullopt, "coreutils");
  ASSERT_TRUE(f);
  r = run_program({*f}, po);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->exit_code, 1);
  // Relative argv[0] and a missing log path are caller errors.
  EXPECT_EQ(run_program({"echo"}, po).error().code, ErrorCode::kInvalidArgument);
  po.log_path.clear();
  EXPECT_EQ(run_program({*echo}, po).error().code, ErrorCode::kInvalidArgument);
  std::error_code ec;
  fs::remove_all(dir, ec);
}

TEST(RunProgramTest, KillsTheProcessGroupAtTheLimit) {
  const std::string dir = make_temp_dir("lvmagp-run-test");
  ASSERT_FALSE(dir.empty());
  // A shell whose child (sleep) would outlive a kill of the shell alone; the marker file
  // appears only if the script ran to its end.
  const std::string script = dir + "/slow.sh";
  {
    std::ofstream s(script);
    s << "#!/bin/sh\nsleep 30\ntouch " << dir << "/finished\n";
  }
  ::chmod(script.c_str(), 0755);
  ProgramOptions po;
  po.log_path = dir + "/slow.log";
  po.time_limit_s = 0.3;
  auto r = run_program({script}, po);
  ASSERT_TRUE(r) << r.error().brief();
  EXPECT_TRUE(r->timed_out);
  EXPECT_EQ(r->signal, SIGKILL);
  EXPECT_FALSE(fs::exists(dir + "/finished"));
  std::error_code ec;
  fs::remove_all(dir, ec);
}

TEST(FindProgramTest, MissingProgramNamesItAndThePackage) {
  auto r = find_program("solve-field", std::string(""), "astrometry.net");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kUnavailable);
  EXPECT_NE(r.error().message.find("solve-field"), std::string::npos);
  EXPECT_NE(r.error().message.find("astrometry.net"), std::string::npos);
  EXPECT_EQ(find_program("/nonexistent/solve-field", std::nullopt, "x").error().code,
            ErrorCode::kUnavailable);
}

TEST_F(AstrometryNetTest, PatchIndexIsBuiltOnceThenReused) {
  const core::SkyPosition centre{Angle::from_deg(kFieldRa), Angle::from_deg(kFieldDec)};
  auto first = patch_index(catalog(), centre, 0.8, backend_options().index);
  ASSERT_TRUE(first) << first.error().brief();
  EXPECT_EQ(first->files.size(), 8u);
  for (const auto& f : first->files) EXPECT_TRUE(fs::exists(f)) << f;
  EXPECT_GT(first->n_stars, 1000);
  EXPECT_NEAR(first->radius_deg, 1.0, 1e-12);
  // A hint 0.1 deg away whose 0.8-deg cone still lies inside the 1-deg patch: the cached patch,
  // whether this call or an earlier test built it.
  auto second = patch_index(catalog(), offset_position(kFieldRa, kFieldDec, 0.1, 70.0), 0.8,
                            backend_options().index);
  ASSERT_TRUE(second) << second.error().brief();
  EXPECT_TRUE(second->reused);
  EXPECT_EQ(second->dir, first->dir);
  EXPECT_EQ(second->files, first->files);
  // Other scales are other content: not reused (one small-quad scale keeps this build quick).
  auto other_opts = backend_options().index;
  other_opts.scales = {7};
  auto other = patch_index(catalog(), centre, 0.8, other_opts);
  ASSERT_TRUE(other) << other.error().brief();
  EXPECT_FALSE(other->reused);
  EXPECT_NE(other->dir, first->dir);
  EXPECT_EQ(other->files.size(), 1u);
}

struct Truth {
  double pa_deg;
  int parity;
  double hint_offset_deg;
};

class AstrometryNetSolveTest : public AstrometryNetTest,
                               public ::testing::WithParamInterface<Truth> {};

TEST_P(AstrometryNetSolveTest, SolvesAFrameOfKnownWcs) {
  const Truth t = GetParam();
  FrameSpec spec;
  spec.ra_deg = kFieldRa;
  spec.dec_deg = kFieldDec;
  spec.pa_deg = t.pa_deg;
  spec.parity = t.parity;
  spec.centroid_sigma_px = 0.1;
  const auto frame = make_frame(catalog(), spec, 17 + static_cast<std::uint64_t>(t.pa_deg));
  ASSERT_GT(frame.n_true, 50);
  auto solver = AstrometryNetSolver::create(*catalog_, backend_options());
  ASSERT_TRUE(solver) << solver.error().brief();
  const auto hint = offset_position(kFieldRa, kFieldDec, t.hint_offset_deg, 200.0);
  auto run = (*solver)->solve_run(frame.stars, solve_options(hint));
  ASSERT_TRUE(run) << run.error().brief();
  const SolveResult& r = run->result;
  ASSERT_TRUE(r.solved) << r.reason << "\n" << run->log_tail;
  ASSERT_EQ(run->indexes.size(), 1u);
  EXPECT_FALSE(fs::exists(run->work_dir)) << "the run directory is removed";

  const double cx = (spec.width_px + 1) / 2.0, cy = (spec.height_px + 1) / 2.0;
  auto truth_centre = frame.truth.pixel_to_sky(cx, cy);
  ASSERT_TRUE(truth_centre);
  // Centre: 1" is the bound. With ~100 stars of 0.1 px (0.1") noise the fit is good to
  // ~0.02" (measured 0.024" and 0.027"); a 0-based/1-based slip (1 px on both axes, 1.4") or a
  // pixel-edge/centre slip (0.5 px, 0.7") would fail the tighter 0.25" here.
  const double centre_err = separation_arcsec(r.centre, *truth_centre);
  RecordProperty("centre_error_arcsec", std::to_string(centre_err));
  std::cout << "centre error " << centre_err << "\" PA error "
            << angle_diff_deg(r.pa.deg(), t.pa_deg) << " deg, " << r.n_matched() << " matched, rms "
            << r.rms_arcsec << "\"\n";
  EXPECT_LT(centre_err, 1.0);
  EXPECT_LT(centre_err, 0.25) << "pixel convention slip?";
  // PA and scale: the frame is 1600 px wide, 0.1 px over 800 px is 0.007 deg; scale to 1e-4.
  EXPECT_LT(angle_diff_deg(r.pa.deg(), t.pa_deg), 0.01) << r.pa.deg();
  EXPECT_NEAR(r.scale_arcsec_per_px, spec.scale_arcsec_per_px, 1e-4 * spec.scale_arcsec_per_px);
  EXPECT_EQ(r.parity, t.parity);
  // Matched stars: named after catalog stars, positions that the true WCS also puts there.
  EXPECT_GE(r.n_matched(), 10);
  for (const auto& m : r.matches) {
    EXPECT_NE(m.catalog_id, 0u);
    auto p = frame.truth.sky_to_pixel({Angle::from_deg(m.ra_deg), Angle::from_deg(m.dec_deg)});
    ASSERT_TRUE(p);
    // 0.1 px centroid noise: 5 sigma per axis is 0.7 px in distance.
    EXPECT_LT(std::hypot((*p)[0] - m.x_px, (*p)[1] - m.y_px), 0.7);
  }
  EXPECT_GT(r.rms_arcsec, 0.0);
  EXPECT_LT(r.rms_arcsec, 0.5);
  EXPECT_GT(r.log_odds, 20.7);
  auto c2 = r.wcs.pixel_to_sky(cx, cy);
  ASSERT_TRUE(c2);
  EXPECT_LT(separation_arcsec(*c2, r.centre), 1e-6);
}

INSTANTIATE_TEST_SUITE_P(Frames, AstrometryNetSolveTest,
                         ::testing::Values(Truth{37.0, +1, 0.2}, Truth{251.5, -1, 0.4}));

TEST_F(AstrometryNetTest, RandomStarsAreNotSolved) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> ux(0.5, 1600.5), uy(0.5, 1100.5), uf(1.0, 1000.0);
  std::vector<ImageStar> stars;
  for (int i = 0; i < 80; ++i) stars.push_back({ux(rng), uy(rng), uf(rng)});
  auto opts = backend_options();
  opts.time_limit_s = 20.0;
  auto solver = AstrometryNetSolver::create(*catalog_, opts);
  ASSERT_TRUE(solver);
  auto r = (*solver)->solve(stars,
                            solve_options({Angle::from_deg(kFieldRa), Angle::from_deg(kFieldDec)}));
  ASSERT_TRUE(r) << r.error().brief();
  EXPECT_FALSE(r->solved);
  EXPECT_FALSE(r->reason.empty());
  EXPECT_EQ(r->parity, 0);
}

TEST_F(AstrometryNetTest, MissingProgramsAreUnavailable) {
  FrameSpec spec;
  spec.ra_deg = kFieldRa;
  spec.dec_deg = kFieldDec;
  const auto frame = make_frame(catalog(), spec, 3);
  // solve-field not on an empty PATH.
  auto opts = backend_options();
  opts.search_path = "";
  auto solver = AstrometryNetSolver::create(*catalog_, opts);
  ASSERT_TRUE(solver) << "creating the backend does not need the programs";
  auto r = (*solver)->solve(frame.stars,
                            solve_options({Angle::from_deg(kFieldRa), Angle::from_deg(kFieldDec)}));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kUnavailable);
  EXPECT_NE(r.error().message.find("solve-field"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("astrometry.net"), std::string::npos) << r.error().message;
  // build-astrometry-index not on an empty PATH, for a patch not in the (fresh) cache.
  const std::string empty_cache = make_temp_dir("lvmagp-anet-empty");
  IndexBuildOptions io;
  io.cache_dir = empty_cache;
  io.search_path = "";
  auto p = patch_index(catalog(), {Angle::from_deg(kFieldRa), Angle::from_deg(kFieldDec)}, 0.5, io);
  ASSERT_FALSE(p);
  EXPECT_EQ(p.error().code, ErrorCode::kUnavailable);
  EXPECT_NE(p.error().message.find("build-astrometry-index"), std::string::npos);
  std::error_code ec;
  fs::remove_all(empty_cache, ec);
}

TEST_F(AstrometryNetTest, TimeLimitKillsASlowSolve) {
  // A stand-in solve-field that never finishes (a shell waiting on a child, so only a kill of
  // the process group ends both).
  const std::string dir = make_temp_dir("lvmagp-anet-slow");
  const std::string fake = dir + "/solve-field";
  {
    std::ofstream s(fake);
    s << "#!/bin/sh\nsleep 60\n";
  }
  ::chmod(fake.c_str(), 0755);
  FrameSpec spec;
  spec.ra_deg = kFieldRa;
  spec.dec_deg = kFieldDec;
  const auto frame = make_frame(catalog(), spec, 4);
  auto opts = backend_options();
  opts.solve_field_program = fake;
  opts.time_limit_s = 0.5;
  auto solver = AstrometryNetSolver::create(*catalog_, opts);
  ASSERT_TRUE(solver);
  auto r = (*solver)->solve(frame.stars,
                            solve_options({Angle::from_deg(kFieldRa), Angle::from_deg(kFieldDec)}));
  ASSERT_TRUE(r) << r.error().brief();
  EXPECT_FALSE(r->solved);
  EXPECT_NE(r->reason.find("time limit"), std::string::npos) << r->reason;
  std::error_code ec;
  fs::remove_all(dir, ec);
}

TEST_F(AstrometryNetTest, BadInputIsAnError) {
  auto solver = AstrometryNetSolver::create(*catalog_, backend_options());
  ASSERT_TRUE(solver);
  const std::vector<ImageStar> three = {{10, 10, 1}, {100, 20, 2}, {50, 300, 3}};
  auto r = (*solver)->solve(three, solve_options({Angle::from_deg(10), Angle::from_deg(10)}));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  const std::vector<ImageStar> four = {{10, 10, 1}, {100, 20, 2}, {50, 300, 3}, {900, 700, 4}};
  r = (*solver)->solve(four, solve_options({Angle::from_deg(10), Angle::from_deg(95)}));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().message.find("95"), std::string::npos);
  SolveOptions zero = solve_options({Angle::from_deg(10), Angle::from_deg(10)});
  zero.scale_arcsec_per_px = 0.0;
  EXPECT_EQ((*solver)->solve(four, zero).error().code, ErrorCode::kInvalidArgument);
  // No hint and no all-sky index in the cache: a clear pointer to `lvmagp index build --all-sky`.
  SolveOptions blind;
  auto b = (*solver)->solve(four, blind);
  ASSERT_FALSE(b);
  EXPECT_EQ(b.error().code, ErrorCode::kNotFound);
  EXPECT_NE(b.error().message.find("--all-sky"), std::string::npos) << b.error().message;
  EXPECT_FALSE(AstrometryNetSolver::create(nullptr));
}

}  // namespace
}  // namespace lvmagp::astrometry
