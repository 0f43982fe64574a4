//! Fuzzes the USC-HairSalon `.data` reader: any bytes must give strands or an error,
//! never a panic, a hang or an allocation beyond the input's size. Accepted input must
//! re-encode to the very same bytes (the format has one encoding per strand set).
#![no_main]
use libfuzzer_sys::fuzz_target;
use strandhead_io::data;

fuzz_target!(|bytes: &[u8]| {
    if let Ok(strands) = data::parse(bytes, "fuzz.data") {
        let again = data::encode(&strands, "fuzz.data").expect("parsed strands must encode");
        assert_eq!(again, bytes, "re-encoding changed the bytes");
    }
});
