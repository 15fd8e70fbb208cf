//! `include/chain.h` is what cbindgen writes from `chain_capi/src/lib.rs` with
//! `chain_capi/cbindgen.toml`: a stale header fails here. `CHAIN_UPDATE_HEADER=1 cargo test
//! -p chain_capi --test header` writes it.

use std::path::Path;

#[test]
fn the_header_is_fresh() {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config =
        cbindgen::Config::from_file(crate_dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let mut generated = Vec::new();
    cbindgen::Builder::new()
        .with_crate(crate_dir)
        .with_config(config)
        .generate()
        .expect("cbindgen reads the crate")
        .write(&mut generated);
    let generated = String::from_utf8(generated).expect("UTF-8");
    let path = crate_dir.join("../include/chain.h");
    if std::env::var_os("CHAIN_UPDATE_HEADER").is_some() {
        std::fs::write(&path, &generated).expect("write include/chain.h");
    }
    let checked_in = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        checked_in == generated,
        "include/chain.h is stale: regenerate it with CHAIN_UPDATE_HEADER=1 cargo test -p chain_capi --test header"
    );
    for name in [
        "chain_create",
        "chain_ncoupled_dof",
        "chain_init",
        "chain_step",
        "chain_step_acc",
        "chain_get_fast_tens",
        "chain_get_line_node_pos",
        "chain_serialize",
        "chain_deserialize",
        "chain_close",
        "chain_last_error",
        "typedef struct ChainSystem ChainSystem",
    ] {
        assert!(generated.contains(name), "the header lacks {name}");
    }
}
