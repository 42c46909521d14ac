# lvmagp observatory configuration: the SDSS-V Local Volume Mapper at Las Campanas.
#
# Every key lvmagp reads is listed here with its default value; this file parses to exactly the
# built-in defaults (core::default_observatory_config()). A file may set any subset of keys:
# the rest keep their defaults. An unknown key or a value of the wrong type is an error naming
# the file, the line and the key path. Units are in the key names (_deg, _m, _dt, _px, _adu,
# _arcsec). Reference: docs/configuration.md.

site:
  # A preset: lco (LVM enclosure, as PWI4 uses it) or khao (the paper's test site).
  preset: lco
  # Explicit keys override the preset (geodetic WGS84, longitude east-positive). The values of
  # the lco preset, for reference:
  # name: lco
  # latitude_deg: -29.01091
  # longitude_deg: -70.70056
  # height_m: 2280

# One entry per telescope unit; the name is also the actor name part (lvm.<name>.pwi).
# A name not listed here adds a telescope, which then needs its own cameras.
telescopes:
  sci:
    has_kmirror: true          # K-mirror derotator lvm.sci.km
    has_fiber_selector: false
    cameras: [east, west]      # guide cameras (lvm.sci.agcam east/west)
    plate_scale_arcsec_per_px: 1.009  # guide-camera pixel scale (9 um at f = 1839.8 mm)
    # Each camera's place on the 5000 x 2000 full frame, by name; a camera not listed takes
    # LVM's measured placement (lvmguider's transformations.py), so a telescope that is not
    # LVM's lists all of its cameras, e.g. one 1280 x 1024 chip centred on the IFU pixel:
    #   camera_placements:
    #     east: {rotation_deg: 0, shift_x_px: 1860.5, shift_z_px: 488.5, width_px: 1280, height_px: 1024}
    camera_placements: {}
    focuser:                   # DT = 0.002 * (steps + 20000) (lvmtan TRANS.DT)
      travel_min_dt: -2        # -21000 steps
      travel_max_dt: 82        # +21000 steps
      home_dt: 40              # where the focuser homes
  skye:
    has_kmirror: true
    has_fiber_selector: false
    cameras: [east, west]
    plate_scale_arcsec_per_px: 1.009
    focuser:
      travel_min_dt: -2
      travel_max_dt: 82
      home_dt: 40
  skyw:
    has_kmirror: true
    has_fiber_selector: false
    cameras: [east, west]
    plate_scale_arcsec_per_px: 1.009
    focuser:
      travel_min_dt: -2
      travel_max_dt: 82
      home_dt: 40
  spec:
    has_kmirror: false         # no K-mirror on spec
    has_fiber_selector: true   # lvm.spec.fibsel
    cameras: [east]            # one guide camera only
    plate_scale_arcsec_per_px: 1.009
    focuser:
      travel_min_dt: -2
      travel_max_dt: 82
      home_dt: 40
    # The wheel as built (any telescope may set it; used with has_fiber_selector). lvmtan's
    # status gives motor steps only, so the guider names the holes from this table.
    fiber_selector:
      full_turn_steps: 17939   # motor steps per turn (lvmtan FULLTURN)
      positions:               # NAME: steps in [0, full_turn_steps), listing order; replaces the
        P1-1: 1650             # whole table (lvm.spec.fibsel-dev.conf, gort mask_positions)
        P1-2: 215
        P1-3: 16610
        P1-4: 15180
        P1-5: 13640
        P1-6: 12205
        P1-7: 10645
        P1-8: 9205
        P1-9: 7665
        P1-10: 6205
        P1-11: 4645
        P1-12: 3210
        P2-1: 15885
        P2-2: 14335
        P2-3: 12885
        P2-4: 11375
        P2-5: 9915
        P2-6: 8395
        P2-7: 6940
        P2-8: 5405
        P2-9: 3945
        P2-10: 2395
        P2-11: 935
        P2-12: 17340

# Where lvm.<tel>.agcam writes its frames, <dir>/<SJD>/lvm.<tel>.agcam.<camera>_<seqno>.fits
# (lvmcam's dirname). Not writable: the actor warns and writes under $XDG_DATA_HOME/lvmagp/agcam
# (else ~/.local/share/lvmagp/agcam, else /tmp/lvmagp/agcam). `lvmagp sim --data-dir` overrides it.
agcam_data_dir: /data/agcam

# The paper's thresholds (Sec. 3).
thresholds:
  saturation_adu: 60000               # stars with a peak above this are not used
  edge_margin_px: 20                  # stars closer than this to the edge are not used
  isolation_fwhm: 5                   # a neighbour within this many FWHMs spoils a star
  guide_star_count: 3                 # guide stars selected per camera
  search_box_px: 30                   # a registered star is searched for in a 30x30 box
  max_flux_change_fraction: 0.3       # a larger flux change means a different star
  min_correction_px: 0.3              # smaller field offsets are not corrected
  acquisition_tolerance_arcsec: 1     # acquisition iterates until the offset is below this
