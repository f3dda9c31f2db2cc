//! Derives behind `skyrs_api::Ports` and `skyrs_api::ModuleConfig`: a module type declares its
//! ports as one enum and its configuration as one struct, and everything else (port indices,
//! port specs, config keys with types, defaults and docs) is generated from them. The traits
//! and their documentation live in `skyrs-api`; this crate only writes the impls.

mod config;
mod docs;
mod ports;

use proc_macro::TokenStream;

/// Implements `skyrs_api::Ports` for a fieldless enum: one variant per port, in order.
/// See `skyrs_api::Ports` for the attribute syntax.
#[proc_macro_derive(Ports, attributes(port))]
pub fn derive_ports(input: TokenStream) -> TokenStream {
    let input = syn::parse_macro_input!(input as syn::DeriveInput);
    ports::expand(&input)
        .unwrap_or_else(syn::Error::into_compile_error)
        .into()
}

/// Implements `skyrs_api::ModuleConfig` for a struct with named fields: one config key per
/// field. See `skyrs_api::ModuleConfig` for the attribute syntax.
#[proc_macro_derive(ModuleConfig, attributes(config))]
pub fn derive_module_config(input: TokenStream) -> TokenStream {
    let input = syn::parse_macro_input!(input as syn::DeriveInput);
    config::expand(&input)
        .unwrap_or_else(syn::Error::into_compile_error)
        .into()
}
