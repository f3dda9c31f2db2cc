//! `#[derive(Ports)]`: a fieldless enum, one variant per port, becomes the module's port table.

use crate::docs::{doc_string, snake_case};
use proc_macro2::TokenStream;
use quote::quote;
use syn::ext::IdentExt;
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
    /// `after = INPUT.SLOT`, any number of times.
    after: Vec<After>,
}

/// `after = INPUT.SLOT`: a slot's deliveries come after the same signal reached slot `SLOT`
/// of the module feeding input `INPUT`. Both are script names, so keywords (`return`) are
/// allowed.
struct After {
    input: Ident,
    slot: Ident,
}

impl Parse for After {
    fn parse(stream: ParseStream) -> syn::Result<Self> {
        let input = Ident::parse_any(stream)?;
        stream.parse::<Token![.]>()?;
        let slot = Ident::parse_any(stream)?;
        Ok(After { input, slot })
    }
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
            after: Vec::new(),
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
                "after" => {
                    if attr.kind != "slot" {
                        return Err(syn::Error::new(
                            flag.span(),
                            "`after = INPUT.SLOT` orders a slot's deliveries; this port is not a slot",
                        ));
                    }
                    input.parse::<Token![=]>()?;
                    attr.after.push(input.parse()?);
                }
                other => {
                    return Err(syn::Error::new(
                        flag.span(),
                        format!(
                            "unknown port option `{other}` (expected required, many, max = N, name = \"...\", after = INPUT.SLOT)"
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

/// One variant: a port of its own, or a flattened set of ports shared with other modules.
enum Entry<'a> {
    Port {
        ident: &'a Ident,
        name: String,
        spec: TokenStream,
    },
    Flatten {
        ident: &'a Ident,
        ty: &'a syn::Type,
    },
}

fn is_flatten(attr: &syn::Attribute) -> bool {
    attr.parse_args::<Ident>().is_ok_and(|i| i == "flatten")
}

pub fn expand(input: &DeriveInput) -> syn::Result<TokenStream> {
    let Data::Enum(data) = &input.data else {
        return Err(syn::Error::new(
            input.ident.span(),
            "#[derive(Ports)] goes on an enum with one variant per port",
        ));
    };
    let name = &input.ident;
    let mut entries = Vec::new();
    let mut seen: Vec<((String, String), proc_macro2::Span)> = Vec::new();
    // The inputs named by `after = INPUT.SLOT`, checked once every port is known.
    let mut orders: Vec<Ident> = Vec::new();
    for v in &data.variants {
        let attrs: Vec<_> = v
            .attrs
            .iter()
            .filter(|a| a.path().is_ident("port"))
            .collect();
        let [attr] = attrs.as_slice() else {
            return Err(syn::Error::new(
                v.ident.span(),
                "each port variant needs exactly one #[port(KIND, TYPE, ...)] or #[port(flatten)] attribute",
            ));
        };
        if v.discriminant.is_some() {
            return Err(syn::Error::new(
                v.span(),
                "a port variant has no explicit discriminant (its index is its position)",
            ));
        }
        if is_flatten(attr) {
            let syn::Fields::Unnamed(fields) = &v.fields else {
                return Err(syn::Error::new(
                    v.span(),
                    "a flattened variant holds one other `Ports` enum: `Learner(LearnerPort)`",
                ));
            };
            let [field] = fields.unnamed.iter().collect::<Vec<_>>()[..] else {
                return Err(syn::Error::new(
                    v.span(),
                    "a flattened variant holds exactly one type",
                ));
            };
            entries.push(Entry::Flatten {
                ident: &v.ident,
                ty: &field.ty,
            });
            continue;
        }
        if !v.fields.is_empty() {
            return Err(syn::Error::new(
                v.span(),
                "a port variant has no fields (or is `#[port(flatten)] Name(OtherPorts)`)",
            ));
        }
        let attr: PortAttr = attr.parse_args()?;
        let doc = doc_string(&v.attrs).ok_or_else(|| {
            syn::Error::new(v.ident.span(), "document the port with a /// comment")
        })?;
        let port_name = attr
            .name
            .as_ref()
            .map_or_else(|| snake_case(&v.ident.to_string()), LitStr::value);
        // One name may serve two kinds (an `action` signal and an `action` out): a connection
        // picks the port by the kind of its other end. Two ports of one name and kind would be
        // ambiguous.
        let key = (port_name.clone(), attr.kind.to_string());
        if let Some((_, first)) = seen.iter().find(|(k, _)| *k == key) {
            let mut e = syn::Error::new(
                v.ident.span(),
                format!("a second {} port named `{port_name}`", key.1),
            );
            e.combine(syn::Error::new(*first, "the first one"));
            return Err(e);
        }
        seen.push((key, v.ident.span()));
        let kind = &attr.kind;
        let ty = port_type(&attr.ty);
        let mut spec = match &attr.ret {
            Some(ret) => {
                let ret = port_type(ret);
                quote!(::skyrs_api::PortSpec::#kind(#port_name, #ty, #ret, #doc))
            }
            None => quote!(::skyrs_api::PortSpec::#kind(#port_name, #ty, #doc)),
        };
        if attr.required {
            spec = quote!(#spec.required());
        }
        match &attr.max {
            Some(None) => spec = quote!(#spec.max_connections(None)),
            Some(Some(n)) => spec = quote!(#spec.max_connections(Some(#n))),
            None => {}
        }
        for After { input, slot } in &attr.after {
            let (input_name, slot_name) = (input.unraw().to_string(), slot.unraw().to_string());
            spec = quote!(#spec.after(#input_name, #slot_name));
        }
        orders.extend(attr.after.into_iter().map(|a| a.input));
        entries.push(Entry::Port {
            ident: &v.ident,
            name: port_name,
            spec,
        });
    }

    // A flattened enum's ports are not known here; the registry checks those orders.
    if !entries.iter().any(|e| matches!(e, Entry::Flatten { .. })) {
        for input in &orders {
            let name = input.unraw().to_string();
            if !seen.iter().any(|((n, k), _)| *n == name && k == "input") {
                return Err(syn::Error::new(
                    input.span(),
                    format!(
                        "`after = {name}.SLOT` names an input `{name}` this module does not have"
                    ),
                ));
            }
        }
    }

    // Each entry's first index: the sum of the sizes before it.
    let mut offset = quote!(0usize);
    let mut count_parts = Vec::new();
    let mut push_specs = Vec::new();
    let mut index_arms = Vec::new();
    let mut from_arms = Vec::new();
    let mut name_arms = Vec::new();
    let mut from_impls = Vec::new();
    for entry in &entries {
        match entry {
            Entry::Port {
                ident,
                name: port_name,
                spec,
            } => {
                push_specs.push(quote!(specs.push(#spec);));
                index_arms.push(quote!(Self::#ident => #offset,));
                from_arms.push(quote!(
                    if index == #offset {
                        return ::core::option::Option::Some(Self::#ident);
                    }
                ));
                name_arms.push(quote!(Self::#ident => #port_name,));
                count_parts.push(quote!(1usize));
                offset = quote!((#offset + 1usize));
            }
            Entry::Flatten { ident, ty } => {
                let count = quote!(<#ty as ::skyrs_api::Ports>::COUNT);
                push_specs.push(quote!(specs.extend(<#ty as ::skyrs_api::Ports>::specs());));
                index_arms.push(
                    quote!(Self::#ident(inner) => #offset + ::skyrs_api::Ports::index(inner),),
                );
                from_arms.push(quote!(
                    if (#offset..#offset + #count).contains(&index) {
                        return <#ty as ::skyrs_api::Ports>::from_index(index - #offset).map(Self::#ident);
                    }
                ));
                name_arms.push(quote!(Self::#ident(inner) => ::skyrs_api::Ports::name(inner),));
                from_impls.push(quote!(
                    impl ::core::convert::From<#ty> for #name {
                        fn from(inner: #ty) -> Self {
                            Self::#ident(inner)
                        }
                    }
                ));
                count_parts.push(count.clone());
                offset = quote!((#offset + #count));
            }
        }
    }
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
        #(#from_impls)*
        impl #impl_generics ::skyrs_api::Ports for #name #ty_generics #where_clause {
            const COUNT: usize = 0usize #(+ #count_parts)*;
            fn specs() -> ::std::vec::Vec<::skyrs_api::PortSpec> {
                let mut specs = ::std::vec::Vec::with_capacity(Self::COUNT);
                #(#push_specs)*
                specs
            }
            #[inline]
            fn index(self) -> usize {
                match self {
                    #(#index_arms)*
                }
            }
            #[inline]
            fn from_index(index: usize) -> ::core::option::Option<Self> {
                #(#from_arms)*
                ::core::option::Option::None
            }
            fn name(self) -> &'static str {
                match self {
                    #(#name_arms)*
                }
            }
        }
    })
}
