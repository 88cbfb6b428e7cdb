# Shared by scripts/fuzz-smoke and scripts/fuzz-campaign (sourced, not run).
# The fuzz crate is fuzz/ (cargo-fuzz, libFuzzer); it needs a nightly toolchain.
FUZZ_TARGETS="dem_geotiff dem_asc_prj dem_hgt dem_xyz dem_las area_geojson area_kml area_csv area_shp zone_file plan_json mavlink_frame mission_upload dataflash"
# Sanitizer off: the fuzzed code is safe Rust, and without ASan it builds and runs
# several times faster; libFuzzer still catches panics, hangs and memory blow-ups.
FUZZ_BUILD_FLAGS="-s none"
# Where cargo fuzz build puts the targets (run directly: a source edit during a
# campaign does not rebuild them under it).
# cargo honours CARGO_TARGET_DIR (relative to the fuzz crate, where cargo fuzz runs).
fuzz_target_dir="${CARGO_TARGET_DIR:-fuzz/target}"
case "$fuzz_target_dir" in /*) ;; *) [ -n "${CARGO_TARGET_DIR:-}" ] && fuzz_target_dir="$PWD/fuzz/$fuzz_target_dir" || fuzz_target_dir="$PWD/$fuzz_target_dir" ;; esac
FUZZ_BIN="$fuzz_target_dir/$(rustc +nightly -vV 2>/dev/null | sed -n 's/^host: //p')/release"
# Logs of the smoke run and the campaign.
FUZZ_LOGS="$PWD/fuzz/logs"

fuzz_dict() {
  case "$1" in
    dem_geotiff) echo "-dict=fuzz/dict/tiff.dict" ;;
    dem_asc_prj) echo "-dict=fuzz/dict/asc.dict" ;;
    area_geojson | plan_json | zone_file) echo "-dict=fuzz/dict/json.dict" ;;
    area_kml) echo "-dict=fuzz/dict/kml.dict" ;;
    *) echo "" ;;
  esac
}

# Exits 0 with a message when the nightly toolchain or cargo-fuzz is missing.
fuzz_require() {
  if ! cargo +nightly --version >/dev/null 2>&1; then
    echo "$1: no nightly toolchain (cargo +nightly); skipping the fuzz stage (rustup toolchain install nightly to run it)"
    exit 0
  fi
  if ! cargo +nightly fuzz --version >/dev/null 2>&1; then
    echo "$1: cargo-fuzz is not installed; skipping the fuzz stage (cargo install cargo-fuzz to run it)"
    exit 0
  fi
}

# The same limits in the smoke run and the campaign: an input taking over 10 s
# is a hang, over 2 GiB resident or a single 1 GiB allocation an out-of-memory.
FUZZ_LIMITS="-timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=1024 -print_final_stats=1"
