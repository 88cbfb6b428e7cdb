//! The ArduPilot dataflash (.bin) log reader and the flight-log extraction.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = terracover::flightlog::read_from(std::io::Cursor::new(data), "fuzz.bin");
});
