#include "astrometry/index_builder.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <sys/timerfd.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chealpix.h>
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>
#include <system_error>
#include <thread>

#include <fitsio.h>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "astrometry/catalog_table_detail.hpp"

extern char** environ;

namespace lvmagp::astrometry {

namespace fs = std::filesystem;
using core::ErrorCode;

namespace {

constexpr const char* kDebianPackage = "astrometry.net";
constexpr std::size_t kOutputTail = 4096;

// ---- processes ---------------------------------------------------------------------------------

// Closes a file descriptor on scope exit.
struct Fd {
  int fd = -1;
  explicit Fd(int f) : fd(f) {}
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

std::string tail_of_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  const std::streamoff start = std::max<std::streamoff>(0, size - kOutputTail);
  in.seekg(start);
  std::string s(static_cast<std::size_t>(size - start), '\0');
  in.read(s.data(), static_cast<std::streamsize>(s.size()));
  return s;
}

// Waits for the child behind pidfd until it exits or the timerfd fires. True when it exited.
bool wait_exit_or_deadline(int pidfd, int timerfd) {
  pollfd fds[2] = {{pidfd, POLLIN, 0}, {timerfd, POLLIN, 0}};
  for (;;) {
    const int n = ::poll(fds, 2, -1);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return false;  // treat a failing poll as a deadline: the child is killed
    if (fds[0].revents) return true;
    if (fds[1].revents) return false;
  }
}

// Without pidfd (kernels before 5.3): poll the child every 10 ms until the timerfd fires.
bool wait_exit_or_deadline_polling(pid_t pid, int timerfd) {
  pollfd fd = {timerfd, POLLIN, 0};
  for (;;) {
    siginfo_t info{};
    if (::waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOHANG | WNOWAIT) == 0 &&
        info.si_pid == pid)
      return true;
    const int n = ::poll(&fd, 1, 10);
    if (n > 0) return false;
  }
}

// ---- FITS tables
// ---------------------------------------------------------------------------------

using detail::fits_error_text;

// Writes RA, DEC (deg) and MAG columns as a binary table in HDU 1, replacing the file.
core::Status write_star_table(const std::string& path, const std::vector<CatalogStar>& stars) {
  int status = 0;
  fitsfile* raw = nullptr;
  const std::string name = "!" + path;
  fits_create_file(&raw, name.c_str(), &status);
  if (status)
    return core::fail(ErrorCode::kIo, fmt::format("cannot create FITS table {}: {}", path,
                                                  fits_error_text(status)));
  detail::FitsFile f(raw);
  char c_ra[] = "RA", c_dec[] = "DEC", c_mag[] = "MAG";
  char f_d[] = "1D", f_e[] = "1E";
  char u_deg[] = "deg", u_mag[] = "mag";
  char* ttype[] = {c_ra, c_dec, c_mag};
  char* tform[] = {f_d, f_d, f_e};
  char* tunit[] = {u_deg, u_deg, u_mag};
  char extname[] = "CATALOG";
  fits_create_tbl(raw, BINARY_TBL, static_cast<LONGLONG>(stars.size()), 3, ttype, tform, tunit,
                  extname, &status);
  std::vector<double> ra(stars.size()), dec(stars.size());
  std::vector<float> mag(stars.size());
  for (std::size_t i = 0; i < stars.size(); ++i) {
    ra[i] = stars[i].ra_deg;
    dec[i] = stars[i].dec_deg;
    mag[i] = static_cast<float>(stars[i].mag);
  }
  const auto n = static_cast<LONGLONG>(stars.size());
  if (n > 0) {
    fits_write_col(raw, TDOUBLE, 1, 1, 1, n, ra.data(), &status);
    fits_write_col(raw, TDOUBLE, 2, 1, 1, n, dec.data(), &status);
    fits_write_col(raw, TFLOAT, 3, 1, 1, n, mag.data(), &status);
  }
  raw = f.release();
  fits_close_file(raw, &status);
  if (status)
    return core::fail(ErrorCode::kIo,
                      fmt::format("cannot write FITS table {}: {}", path, fits_error_text(status)));
  return core::ok();
}

// ---- the cache
// -----------------------------------------------------------------------------------

constexpr const char* kManifest = "patch.txt";

std::string scales_text(const std::vector<int>& scales) {
  return fmt::format("{}", fmt::join(scales, ","));
}

core::Status write_manifest(const std::string& dir, const IndexPatch& p) {
  std::ofstream out(dir + "/" + kManifest);
  out << fmt::format("ra_deg {:.9f}\ndec_deg {:.9f}\nradius_deg {:.9f}\nmag_limit {:.3f}\n",
                     p.centre.ra.deg(), p.centre.dec.deg(), p.radius_deg, p.mag_limit);
  out << "catalog " << p.catalog_name << "\n";
  out << "scales " << scales_text(p.scales) << "\n";
  out << "n_stars " << p.n_stars << "\n";
  for (const auto& f : p.files) out << "file " << fs::path(f).filename().string() << "\n";
  out.close();
  if (!out) return core::fail(ErrorCode::kIo, fmt::format("cannot write the manifest in {}", dir));
  return core::ok();
}

// A patch from its manifest; nullopt when the directory holds no complete patch.
std::optional<IndexPatch> read_manifest(const fs::path& dir) {
  std::ifstream in(dir / kManifest);
  if (!in) return std::nullopt;
  IndexPatch p;
  p.dir = dir.string();
  double ra = NAN, dec = NAN;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "ra_deg")
      ls >> ra;
    else if (key == "dec_deg")
      ls >> dec;
    else if (key == "radius_deg")
      ls >> p.radius_deg;
    else if (key == "mag_limit")
      ls >> p.mag_limit;
    else if (key == "catalog") {
      // The rest of the line: a catalog's name may hold spaces ("gaia.csv (12 stars)").
      std::getline(ls >> std::ws, p.catalog_name);
    } else if (key == "n_stars")
      ls >> p.n_stars;
    else if (key == "scales") {
      std::string s;
      ls >> s;
      std::istringstream ss(s);
      std::string item;
      while (std::getline(ss, item, ',')) p.scales.push_back(std::atoi(item.c_str()));
    } else if (key == "file") {
      std::string f;
      ls >> f;
      p.files.push_back((dir / f).string());
    }
  }
  if (!std::isfinite(ra) || !std::isfinite(dec) || p.files.empty()) return std::nullopt;
  for (const auto& f : p.files)
    if (std::error_code ec; !fs::exists(f, ec)) return std::nullopt;
  p.centre = {core::Angle::from_deg(ra), core::Angle::from_deg(dec)};
  p.reused = true;
  return p;
}

bool same_content(const IndexPatch& p, const std::string& catalog_name, double mag_limit,
                  const std::vector<int>& scales) {
  return p.catalog_name == catalog_name && std::abs(p.mag_limit - mag_limit) < 1e-3 &&
         p.scales == scales;
}

core::Result<std::string> ensure_dir(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec)
    return core::fail(ErrorCode::kIo, fmt::format("cannot create the index cache directory {}: {}",
                                                  dir, ec.message()));
  return dir;
}

// Catalog names may hold '+' (tycho2+synthetic): keep directory names to [A-Za-z0-9._-].
std::string safe_name(std::string s) {
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '-' && c != '_') c = '_';
  return s;
}

std::string scale_file_name(int scale) {
  return fmt::format("index-{:+03d}.fits", scale);
}

// One index file: build-astrometry-index -P scale on the input table.
core::Status build_one_scale(const std::string& program, const std::string& input,
                             const std::string& work, int scale, int id_base, std::size_t n_stars,
                             const IndexBuildOptions& options) {
  const std::string name = scale_file_name(scale);
  const std::vector<std::string> argv = {
      program, "-i", input, "-e", "1", "-o", work + "/" + name, "-P", std::to_string(scale),
      // Sort by MAG ascending (brightest first), positions in RA/DEC, occupied cells only (-E:
      // without it a 5000-star patch takes 118 s at -P 0 instead of 1.1 s, measured), in memory
      // (-M), temp files in the build directory.
      "-S", "MAG", "-A", "RA", "-D", "DEC", "-E", "-M", "-t", work, "-I",
      std::to_string(id_base + scale)};
  ProgramOptions po;
  po.time_limit_s = options.time_limit_s;
  po.search_path = options.search_path;
  po.log_path = work + "/" + name + ".log";
  auto run = run_program(argv, po);
  if (!run) return tl::unexpected(run.error());
  if (run->timed_out)
    return core::fail(ErrorCode::kTimeout,
                      fmt::format("build-astrometry-index -P {} for {} stars did not finish "
                                  "within {} s (IndexBuildOptions::time_limit_s)",
                                  scale, n_stars, options.time_limit_s));
  if (run->exit_code != 0)
    return core::fail(ErrorCode::kInternal,
                      fmt::format("build-astrometry-index -P {} failed (exit {}, signal {}): {}",
                                  scale, run->exit_code, run->signal, last_lines(run->output, 3)));
  return core::ok();
}

// Builds one patch into a private directory under `root`, then renames it to `final_name`.
core::Result<IndexPatch> build_patch(const Catalog& catalog, core::SkyPosition centre,
                                     double radius_deg, double mag_limit, const std::string& root,
                                     const std::string& final_name, int id_base,
                                     const IndexBuildOptions& options) {
  auto program = find_program(options.build_program, options.search_path, kDebianPackage);
  if (!program) return tl::unexpected(program.error());
  ConeQuery query{centre.ra.wrap_0_360().deg(), centre.dec.deg(), radius_deg, mag_limit};
  auto stars = catalog.cone(query);
  if (!stars) return tl::unexpected(stars.error());
  if (stars->size() < 4)
    return core::fail(
        ErrorCode::kNotFound,
        fmt::format("catalog {} has {} stars within {} deg of ({:.4f}, {:+.4f}): "
                    "too few for an index",
                    catalog.name(), stars->size(), radius_deg, query.ra_deg, query.dec_deg));
  std::string tmpl = root + "/.build-XXXXXX";
  if (::mkdtemp(tmpl.data()) == nullptr)
    return core::fail(ErrorCode::kIo, fmt::format("cannot create a build directory in {}: {}", root,
                                                  std::strerror(errno)));
  const std::string work = tmpl;
  auto cleanup = [&work] {
    std::error_code ec;
    fs::remove_all(work, ec);
  };
  const std::string input = work + "/catalog.fits";
  if (auto s = write_star_table(input, *stars); !s) {
    cleanup();
    return tl::unexpected(s.error());
  }
  IndexPatch patch;
  patch.centre = {centre.ra.wrap_0_360(), centre.dec};
  patch.radius_deg = radius_deg;
  patch.mag_limit = mag_limit;
  patch.catalog_name = catalog.name();
  patch.scales = options.scales;
  patch.n_stars = static_cast<int>(stars->size());
  // One build-astrometry-index run per scale, parallel_builds at a time (each is one thread).
  const std::size_t n = options.scales.size();
  std::vector<core::Status> status(n, core::ok());
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t i = next++; i < n; i = next++)
      status[i] = build_one_scale(*program, input, work, options.scales[i], id_base, stars->size(),
                                  options);
  };
  {
    std::vector<std::jthread> pool;
    const std::size_t threads =
        std::min<std::size_t>(n, static_cast<std::size_t>(options.parallel_builds));
    try {
      for (std::size_t t = 1; t < threads; ++t) pool.emplace_back(worker);
    } catch (const std::system_error&) {
      // No more threads: the ones started and this one share the remaining scales.
    }
    worker();
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!status[i]) {
      cleanup();
      return tl::unexpected(status[i].error());
    }
    patch.files.push_back(work + "/" + scale_file_name(options.scales[i]));
  }
  std::error_code ec;
  fs::remove(input, ec);
  const std::string final_dir = root + "/" + final_name;
  for (auto& f : patch.files) f = final_dir + "/" + fs::path(f).filename().string();
  if (auto s = write_manifest(work, patch); !s) {
    cleanup();
    return tl::unexpected(s.error());
  }
  fs::rename(work, final_dir, ec);
  if (ec) {
    // Another builder won the race (or a stale directory is in the way): use what is there.
    cleanup();
    auto there = read_manifest(final_dir);
    if (there) return *there;
    return core::fail(ErrorCode::kIo, fmt::format("cannot move the built index to {}: {}",
                                                  final_dir, ec.message()));
  }
  patch.dir = final_dir;
  patch.reused = false;
  return patch;
}

// A tile's centre and the radius of a cone around it holding the whole tile.
struct Tile {
  core::SkyPosition centre;
  double radius_deg = 0.0;
};

Tile tile_cone(int nside, long tile) {
  double theta = 0, phi = 0;
  pix2ang_nest(nside, tile, &theta, &phi);
  const core::Angle ra = core::Angle::from_rad(phi),
                    dec = core::Angle::from_rad(std::numbers::pi / 2 - theta);
  // The farthest of the tile's sub-pixels at 32x the resolution, plus one sub-pixel size.
  const int fine = nside * 32;
  const long per_tile = 32L * 32L;
  double max_deg = 0.0;
  for (long k = 0; k < per_tile; ++k) {
    double t = 0, p = 0;
    pix2ang_nest(fine, tile * per_tile + k, &t, &p);
    const double d = core::separation(ra, dec, core::Angle::from_rad(p),
                                      core::Angle::from_rad(std::numbers::pi / 2 - t))
                         .deg();
    max_deg = std::max(max_deg, d);
  }
  const double fine_size_deg =
      std::sqrt(4.0 * std::numbers::pi / (12.0 * fine * fine)) * 180.0 / std::numbers::pi;
  return {{ra, dec}, max_deg + fine_size_deg};
}

std::string all_sky_dir(const std::string& root, const std::string& catalog_name,
                        const IndexBuildOptions& o) {
  return fmt::format("{}/allsky_{}_n{}_m{:.1f}_s{}", root, safe_name(catalog_name),
                     o.all_sky_tile_nside, o.all_sky_mag_limit, safe_name(scales_text(o.scales)));
}

}  // namespace

std::string last_lines(const std::string& output, int n) {
  std::size_t end = output.size();
  while (end > 0 && output[end - 1] == '\n') --end;
  std::size_t pos = end;
  for (int i = 0; i < n && pos > 0; ++i) {
    pos = output.rfind('\n', pos - 1);
    if (pos == std::string::npos) {
      pos = 0;
      break;
    }
  }
  std::string s = output.substr(pos, end - pos);
  if (!s.empty() && s.front() == '\n') s.erase(0, 1);
  return s;
}

// ---- public ------------------------------------------------------------------------------------

core::Result<std::string> find_program(const std::string& program,
                                       const std::optional<std::string>& search_path,
                                       const std::string& package) {
  auto executable = [](const std::string& p) {
    struct stat st {};
    return ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode) && ::access(p.c_str(), X_OK) == 0;
  };
  if (program.find('/') != std::string::npos) {
    std::error_code ec;
    if (executable(program)) return fs::absolute(program, ec).string();
    return core::fail(
        ErrorCode::kUnavailable,
        fmt::format("{} is not an executable file (Debian package {})", program, package));
  }
  const char* env = std::getenv("PATH");
  const std::string path = search_path ? *search_path : (env ? env : "");
  std::istringstream dirs(path);
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    if (dir.empty()) continue;
    const std::string candidate = dir + "/" + program;
    if (executable(candidate)) return candidate;
  }
  return core::fail(ErrorCode::kUnavailable,
                    fmt::format("{} not found on the PATH '{}': install Debian's {} package "
                                "(apt-get install {})",
                                program, path, package, package));
}

core::Result<ProgramRun> run_program(const std::vector<std::string>& argv,
                                     const ProgramOptions& options) {
  if (argv.empty() || argv[0].empty() || argv[0][0] != '/')
    return core::fail(ErrorCode::kInvalidArgument,
                      "run_program: argv[0] must be an absolute path (use find_program)");
  if (!std::isfinite(options.time_limit_s) || options.time_limit_s <= 0.0)
    return core::fail(
        ErrorCode::kInvalidArgument,
        fmt::format("ProgramOptions::time_limit_s {} must be > 0", options.time_limit_s));
  if (options.log_path.empty())
    return core::fail(ErrorCode::kInvalidArgument, "ProgramOptions::log_path must be set");

  // The child's environment: ours, with PATH replaced when a search path is given.
  std::vector<std::string> env_store;
  for (char** e = environ; e && *e; ++e)
    if (!options.search_path || std::strncmp(*e, "PATH=", 5) != 0) env_store.emplace_back(*e);
  if (options.search_path) env_store.push_back("PATH=" + *options.search_path);
  std::vector<char*> envp;
  for (auto& s : env_store) envp.push_back(s.data());
  envp.push_back(nullptr);
  std::vector<std::string> args = argv;
  std::vector<char*> cargv;
  for (auto& s : args) cargv.push_back(s.data());
  cargv.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, options.log_path.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  if (!options.working_dir.empty())
    posix_spawn_file_actions_addchdir_np(&actions, options.working_dir.c_str());
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  // Own process group (so the kill reaches solve-field's astrometry-engine too), default
  // signal dispositions and an empty mask, whatever the caller's threads set.
  sigset_t none, all;
  sigemptyset(&none);
  sigfillset(&all);
  posix_spawnattr_setpgroup(&attr, 0);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setsigdefault(&attr, &all);
  posix_spawnattr_setflags(&attr,
                           POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
  pid_t pid = 0;
  const int rc = ::posix_spawn(&pid, cargv[0], &actions, &attr, cargv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attr);
  if (rc != 0)
    return core::fail(ErrorCode::kInternal,
                      fmt::format("cannot start {}: {}", argv[0], std::strerror(rc)));

  // The deadline: a kernel timer armed once (Note 2 of the header).
  Fd timer(::timerfd_create(CLOCK_MONOTONIC, TFD_CLOEXEC));
  itimerspec spec{};
  const double whole = std::floor(options.time_limit_s);
  spec.it_value.tv_sec = static_cast<time_t>(whole);
  spec.it_value.tv_nsec = static_cast<long>((options.time_limit_s - whole) * 1e9);
  if (spec.it_value.tv_sec == 0 && spec.it_value.tv_nsec == 0) spec.it_value.tv_nsec = 1;
  bool exited = false;
  if (timer.fd < 0 || ::timerfd_settime(timer.fd, 0, &spec, nullptr) != 0) {
    ::kill(-pid, SIGKILL);  // no way to enforce the limit: do not let it run unguarded
  } else {
    // The raw syscall: glibc 2.36's <sys/pidfd.h> lacks extern "C" for C++.
    Fd pidfd(static_cast<int>(::syscall(SYS_pidfd_open, pid, 0)));
    exited = pidfd.fd >= 0 ? wait_exit_or_deadline(pidfd.fd, timer.fd)
                           : wait_exit_or_deadline_polling(pid, timer.fd);
  }
  ProgramRun out;
  // Kill the whole group: on the deadline, and after an exit for any leftover grandchildren.
  ::kill(-pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  out.timed_out = !exited;
  if (WIFEXITED(status)) {
    out.exit_code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    out.signal = WTERMSIG(status);
  }
  out.output = tail_of_file(options.log_path);
  return out;
}

core::Status IndexBuildOptions::validate() const {
  auto bad = [](std::string m) { return core::fail(ErrorCode::kInvalidArgument, std::move(m)); };
  if (!std::isfinite(patch_radius_deg) || patch_radius_deg <= 0.0 || patch_radius_deg > 30.0)
    return bad(fmt::format("patch_radius_deg {} must be in (0, 30]", patch_radius_deg));
  if (!std::isfinite(mag_limit) || mag_limit < 4.0 || mag_limit > 25.0)
    return bad(fmt::format("mag_limit {} must be in [4, 25]", mag_limit));
  if (!std::isfinite(all_sky_mag_limit) || all_sky_mag_limit < 4.0 || all_sky_mag_limit > 25.0)
    return bad(fmt::format("all_sky_mag_limit {} must be in [4, 25]", all_sky_mag_limit));
  if (scales.empty()) return bad("scales is empty: give at least one -P preset");
  for (std::size_t i = 0; i < scales.size(); ++i) {
    if (scales[i] < -5 || scales[i] > 19)
      return bad(fmt::format("scales[{}] = {} must be in [-5, 19]", i, scales[i]));
    if (std::count(scales.begin(), scales.end(), scales[i]) > 1)
      return bad(fmt::format("scales[{}] = {} is repeated", i, scales[i]));
  }
  if (build_program.empty()) return bad("build_program is empty");
  if (!std::isfinite(time_limit_s) || time_limit_s <= 0.0)
    return bad(fmt::format("time_limit_s {} must be > 0", time_limit_s));
  if (parallel_builds < 1 || parallel_builds > 64)
    return bad(fmt::format("parallel_builds {} must be in [1, 64]", parallel_builds));
  const int n = all_sky_tile_nside;
  if (n < 1 || n > 16 || (n & (n - 1)) != 0)
    return bad(fmt::format("all_sky_tile_nside {} must be a power of two in [1, 16]", n));
  if (!std::isfinite(all_sky_margin_deg) || all_sky_margin_deg < 0.0 || all_sky_margin_deg > 10.0)
    return bad(fmt::format("all_sky_margin_deg {} must be in [0, 10]", all_sky_margin_deg));
  return core::ok();
}

std::string default_index_cache_dir() {
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg)
    return std::string(xdg) + "/lvmagp/astrometry";
  if (const char* home = std::getenv("HOME"); home && *home)
    return std::string(home) + "/.cache/lvmagp/astrometry";
  return "/tmp/lvmagp-astrometry";
}

core::Result<IndexPatch> patch_index(const Catalog& catalog, core::SkyPosition centre,
                                     double needed_radius_deg, const IndexBuildOptions& options) {
  if (auto v = options.validate(); !v) return tl::unexpected(v.error());
  const double ra = centre.ra.deg(), dec = centre.dec.deg();
  if (!std::isfinite(ra) || !std::isfinite(dec) || dec < -90.0 || dec > 90.0)
    return core::fail(
        ErrorCode::kInvalidArgument,
        fmt::format("patch centre ({}, {}) deg: RA must be finite, Dec in [-90, 90]", ra, dec));
  if (!std::isfinite(needed_radius_deg) || needed_radius_deg <= 0.0 || needed_radius_deg > 30.0)
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("needed radius {} deg must be in (0, 30]", needed_radius_deg));
  auto root = ensure_dir(options.cache_dir.empty() ? default_index_cache_dir() : options.cache_dir);
  if (!root) return tl::unexpected(root.error());
  const std::string name = catalog.name();

  // A cached patch (or all-sky tile) of the same content whose cone contains the needed one;
  // the smallest such patch (fewest stars to load).
  std::optional<IndexPatch> best;
  std::error_code ec;
  auto consider = [&](const fs::path& dir, double mag) {
    auto p = read_manifest(dir);
    if (!p || !same_content(*p, name, mag, options.scales)) return;
    const double sep = core::separation(centre.ra, centre.dec, p->centre.ra, p->centre.dec).deg();
    if (sep + needed_radius_deg > p->radius_deg) return;
    if (!best || p->radius_deg < best->radius_deg) best = *p;
  };
  // The error_code overloads: a cache directory that cannot be listed is an empty cache.
  for (fs::directory_iterator it(*root, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string fname = it->path().filename().string();
    if (fname.rfind("patch_", 0) == 0) consider(it->path(), options.mag_limit);
  }
  if (best) return *best;

  const double radius = std::max(options.patch_radius_deg, needed_radius_deg);
  const std::string final_name = fmt::format(
      "patch_{:08.4f}_{:+08.4f}_r{:.3f}_m{:.1f}_s{}_{}", centre.ra.wrap_0_360().deg(), dec, radius,
      options.mag_limit, safe_name(scales_text(options.scales)), safe_name(name));
  return build_patch(catalog, centre, radius, options.mag_limit, *root, final_name, 1000, options);
}

core::Result<std::vector<IndexPatch>> build_all_sky_index(const Catalog& catalog,
                                                          const IndexBuildOptions& options) {
  if (auto v = options.validate(); !v) return tl::unexpected(v.error());
  auto root = ensure_dir(options.cache_dir.empty() ? default_index_cache_dir() : options.cache_dir);
  if (!root) return tl::unexpected(root.error());
  const std::string dir = all_sky_dir(*root, catalog.name(), options);
  if (auto d = ensure_dir(dir); !d) return tl::unexpected(d.error());
  const int nside = options.all_sky_tile_nside;
  const long n_tiles = 12L * nside * nside;
  std::vector<IndexPatch> out;
  for (long t = 0; t < n_tiles; ++t) {
    const std::string tile_name = fmt::format("tile_{:04d}", t);
    if (auto p = read_manifest(fs::path(dir) / tile_name); p) {
      out.push_back(*p);
      continue;
    }
    const Tile tile = tile_cone(nside, t);
    const double radius = std::min(180.0, tile.radius_deg + options.all_sky_margin_deg);
    auto p = build_patch(catalog, tile.centre, radius, options.all_sky_mag_limit, dir, tile_name,
                         static_cast<int>(10000 + 100 * t), options);
    if (!p) return tl::unexpected(p.error());
    out.push_back(*p);
  }
  return out;
}

core::Result<std::vector<IndexPatch>> find_all_sky_index(const Catalog& catalog,
                                                         const IndexBuildOptions& options) {
  if (auto v = options.validate(); !v) return tl::unexpected(v.error());
  const std::string root =
      options.cache_dir.empty() ? default_index_cache_dir() : options.cache_dir;
  const std::string dir = all_sky_dir(root, catalog.name(), options);
  const long n_tiles = 12L * options.all_sky_tile_nside * options.all_sky_tile_nside;
  std::vector<IndexPatch> out;
  for (long t = 0; t < n_tiles; ++t) {
    auto p = read_manifest(fs::path(dir) / fmt::format("tile_{:04d}", t));
    if (!p)
      return core::fail(ErrorCode::kNotFound,
                        fmt::format("no complete all-sky index in {} (tile {} of {} missing): "
                                    "run `lvmagp index build --all-sky`",
                                    dir, t, n_tiles));
    out.push_back(*p);
  }
  return out;
}

}  // namespace lvmagp::astrometry
