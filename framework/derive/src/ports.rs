//! `#[derive(Ports)]`: a fieldless enum, one variant per port, becomes the module's port table.

use crate::docs::{doc_string, snake_case};
use proc_macro2::TokenStream;
use quote::{format_ident, quote};
use syn::parse::{Parse, ParseStream};
use syn::spanned::Spanned;
use syn::{Data, DeriveInput, Expr, Ident, LitInt, LitStr, Token};

/// One `#[port(...)]` attribute.
struct PortAttr {
    kind: Ident,
    ty: Expr,
    ret: Option<Expr>,
    required: bool,
    /// `Some(None)`: `many` (unlimited); `Some(Some(n))`: `max = n`.
    max: Option<Option<LitInt>>,
    name: Option<LitStr>,
}

const KINDS: &[&str] = &["signal", "slot", "out", "input", "fn_out", "fn_in"];

impl Parse for PortAttr {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let kind: Ident = input.parse()?;
        if !KINDS.contains(&kind.to_string().as_str()) {
            return Err(syn::Error::new(
                kind.span(),
                format!("the port kind must be one of {}", KINDS.join(", ")),
            ));
        }
        input.parse::<Token![,]>()?;
        let ty = type_expr(input)?;
        let ret = if input.peek(Token![->]) {
            input.parse::<Token![->]>()?;
            Some(type_expr(input)?)
        } else {
            None
        };
        let is_fn = kind == "fn_out" || kind == "fn_in";
        if is_fn != ret.is_some() {
            return Err(syn::Error::new(
                ty.span(),
                if is_fn {
                    "a function port is typed `ARG -> RESULT`"
                } else {
                    "only function ports (fn_out, fn_in) have a `-> RESULT` type"
                },
            ));
        }
        let mut attr = PortAttr {
            kind,
            ty,
            ret,
            required: false,
            max: None,
            name: None,
        };
        while input.peek(Token![,]) {
            input.parse::<Token![,]>()?;
            if input.is_empty() {
                break;
            }
            let flag: Ident = input.parse()?;
            match flag.to_string().as_str() {
                "required" => attr.required = true,
                "many" => attr.max = Some(None),
                "max" => {
                    input.parse::<Token![=]>()?;
                    attr.max = Some(Some(input.parse()?));
                }
                "name" => {
                    input.parse::<Token![=]>()?;
                    attr.name = Some(input.parse()?);
                }
                other => {
                    return Err(syn::Error::new(
                        flag.span(),
                        format!(
                            "unknown port option `{other}` (expected required, many, max = N, name = \"...\")"
                        ),
                    ));
                }
            }
        }
        Ok(attr)
    }
}

/// A port type as written: a path, optionally called (`Vector`, `Object("x")`,
/// `FaRef::port_type()`). Parsed by hand because a general expression would take the `-` of
/// `ARG -> RESULT` for a subtraction.
fn type_expr(input: ParseStream) -> syn::Result<Expr> {
    let path: syn::ExprPath = input.parse()?;
    if input.peek(syn::token::Paren) {
        let content;
        let paren = syn::parenthesized!(content in input);
        let args = content.parse_terminated(Expr::parse, Token![,])?;
        Ok(Expr::Call(syn::ExprCall {
            attrs: Vec::new(),
            func: Box::new(Expr::Path(path)),
            paren_token: paren,
            args,
        }))
    } else {
        Ok(Expr::Path(path))
    }
}

/// A type written in the attribute: a bare `Vector` or `Object("x")` means the `PortType`
/// variant; any other expression (e.g. `FaRef::port_type()`) is used as written.
fn port_type(ty: &Expr) -> TokenStream {
    match ty {
        Expr::Path(p) if p.path.get_ident().is_some() => quote!(::skyrs_api::PortType::#p),
        Expr::Call(call) => match &*call.func {
            Expr::Path(p) if p.path.get_ident().is_some() => {
                let args = &call.args;
                quote!(::skyrs_api::PortType::#p(#args))
            }
            _ => quote!(#ty),
        },
        _ => quote!(#ty),
    }
}

pub fn expand(input: &DeriveInput) -> syn::Result<TokenStream> {
    let Data::Enum(data) = &input.data else {
        return Err(syn::Error::new(
            input.ident.span(),
            "#[derive(Ports)] goes on an enum with one variant per port",
        ));
    };
    let name = &input.ident;
    let mut specs = Vec::new();
    let mut names = Vec::new();
    let mut variants = Vec::new();
    let mut seen: Vec<(String, String, proc_macro2::Span)> = Vec::new();
    for v in &data.variants {
        if !v.fields.is_empty() || v.discriminant.is_some() {
            return Err(syn::Error::new(
                v.span(),
                "a port variant has no fields and no explicit discriminant (its index is its position)",
            ));
        }
        let attrs: Vec<_> = v
            .attrs
            .iter()
            .filter(|a| a.path().is_ident("port"))
            .collect();
        let [attr] = attrs.as_slice() else {
            return Err(syn::Error::new(
                v.ident.span(),
                "each port variant needs exactly one #[port(KIND, TYPE, ...)] attribute",
            ));
        };
        let attr: PortAttr = attr.parse_args()?;
        let doc = doc_string(&v.attrs).ok_or_else(|| {
            syn::Error::new(v.ident.span(), "document the port with a /// comment")
        })?;
        let port_name = attr
            .name
            .as_ref()
            .map_or_else(|| snake_case(&v.ident.to_string()), LitStr::value);
        let kind = &attr.kind;
        // A signal and an out may share a name (e.g. a task's `state`: the event and the
        // latest value): the engine picks the one whose kind fits the other end of a link.
        let shareable = |a: &str, b: &str| matches!((a, b), ("signal", "out") | ("out", "signal"));
        let this_kind = kind.to_string();
        if let Some((_, _, first)) = seen
            .iter()
            .find(|(n, k, _)| *n == port_name && !shareable(k, &this_kind))
        {
            let mut e = syn::Error::new(
                v.ident.span(),
                format!(
                    "a second port named `{port_name}` (only a signal and an out may share a name)"
                ),
            );
            e.combine(syn::Error::new(*first, "the first one"));
            return Err(e);
        }
        seen.push((port_name.clone(), this_kind, v.ident.span()));
        let ctor = if kind == "input" {
            format_ident!("input")
        } else {
            kind.clone()
        };
        let ty = port_type(&attr.ty);
        let mut spec = match &attr.ret {
            Some(ret) => {
                let ret = port_type(ret);
                quote!(::skyrs_api::PortSpec::#ctor(#port_name, #ty, #ret, #doc))
            }
            None => quote!(::skyrs_api::PortSpec::#ctor(#port_name, #ty, #doc)),
        };
        if attr.required {
            spec = quote!(#spec.required());
        }
        match &attr.max {
            Some(None) => spec = quote!(#spec.max_connections(None)),
            Some(Some(n)) => spec = quote!(#spec.max_connections(Some(#n))),
            None => {}
        }
        specs.push(spec);
        names.push(port_name);
        variants.push(&v.ident);
    }
    let count = variants.len();
    let indices = 0..count;
    let (impl_generics, ty_generics, where_clause) = input.generics.split_for_impl();
    Ok(quote! {
        impl #impl_generics ::core::clone::Clone for #name #ty_generics #where_clause {
            fn clone(&self) -> Self {
                *self
            }
        }
        impl #impl_generics ::core::marker::Copy for #name #ty_generics #where_clause {}
        impl #impl_generics ::core::fmt::Debug for #name #ty_generics #where_clause {
            fn fmt(&self, f: &mut ::core::fmt::Formatter<'_>) -> ::core::fmt::Result {
                f.write_str(::skyrs_api::Ports::name(*self))
            }
        }
        impl #impl_generics ::core::cmp::PartialEq for #name #ty_generics #where_clause {
            fn eq(&self, other: &Self) -> bool {
                ::skyrs_api::Ports::index(*self) == ::skyrs_api::Ports::index(*other)
            }
        }
        impl #impl_generics ::core::cmp::Eq for #name #ty_generics #where_clause {}
        impl #impl_generics ::skyrs_api::Ports for #name #ty_generics #where_clause {
            const COUNT: usize = #count;
            fn specs() -> ::std::vec::Vec<::skyrs_api::PortSpec> {
                ::std::vec![#(#specs),*]
            }
            fn index(self) -> usize {
                self as usize
            }
            fn from_index(index: usize) -> ::core::option::Option<Self> {
                match index {
                    #(#indices => ::core::option::Option::Some(Self::#variants),)*
                    _ => ::core::option::Option::None,
                }
            }
            fn name(self) -> &'static str {
                const NAMES: [&str; #count] = [#(#names),*];
                NAMES[self as usize]
            }
        }
    })
}
