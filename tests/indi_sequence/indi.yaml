# A telescope that is not LVM's: INDI's simulators behind lvmagp's actors (run.sh). One 1280 x
# 1024 camera of 9 um pixels at f = 1839.8 mm (1.009"/px, as INDI's CCD simulator is set up),
# centred on the full frame's IFU pixel: the simulator draws its pointing at the chip centre,
# FITS (640.5, 512.5) (it truncates star positions to whole pixels). A camera rotator as the
# K-mirror; INDI's focuser simulator's 0-100000 steps are 0-200 DT at 500 steps per DT.
site:
  preset: lco
telescopes:
  ind:
    has_kmirror: true
    has_fiber_selector: false
    cameras: [east]
    plate_scale_arcsec_per_px: 1.009
    camera_placements:
      east: {rotation_deg: 0, shift_x_px: 1860.5, shift_z_px: 488.5, width_px: 1280, height_px: 1024}
    focuser:
      travel_min_dt: 0
      travel_max_dt: 200
      home_dt: 100
