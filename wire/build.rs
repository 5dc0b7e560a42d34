//! Compiles `proto/wmr/messages.proto` (the bus payloads' schemas) and `proto/wmr/events.proto`
//! (the supervisor's events, recorded beside them) with protox (pure Rust: no system `protoc`),
//! generates the Rust types with prost-build, and writes the FileDescriptorSet every recorded
//! message's MCAP schema data is taken from.

use protox::prost::Message as _;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("cargo:rerun-if-changed=proto");
    // include_imports: every transitive dependency (google/protobuf/timestamp.proto, from
    // protox's built-in copy of the well-known types) is in the set, dependencies first.
    let fds = protox::compile(
        ["proto/wmr/messages.proto", "proto/wmr/events.proto"],
        ["proto"],
    )?;
    prost_build::Config::new()
        .enable_type_names()
        .compile_fds(fds.clone())?;
    // Schema bytes: the same set without source info (comments, spans), to keep Schema records
    // small.
    let mut schema_fds = fds;
    for f in &mut schema_fds.file {
        f.source_code_info = None;
    }
    let out = std::path::PathBuf::from(std::env::var("OUT_DIR")?).join("descriptors.bin");
    std::fs::write(out, schema_fds.encode_to_vec())?;
    Ok(())
}
