//! The macro's arguments: `links = <int>, terms = <int>, effects = [<name>, ...]` and,
//! for a kernel in space, `dims = 3` (2, the plane, by default).

use chain_codegen::{EffectSet, MAX_LINKS, MAX_TERMS, Spec};
use proc_macro2::{Span, TokenStream};
use syn::parse::{Parse, ParseStream, Parser};
use syn::punctuated::Punctuated;
use syn::{Ident, LitInt, Token, bracketed};

/// One `key = value`.
enum Arg {
    Number { key: Ident, value: LitInt },
    Effects { key: Ident, names: Vec<Ident> },
}

impl Parse for Arg {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let key: Ident = input.parse()?;
        input.parse::<Token![=]>()?;
        if input.peek(syn::token::Bracket) {
            let content;
            bracketed!(content in input);
            let names = Punctuated::<Ident, Token![,]>::parse_terminated(&content)?;
            Ok(Arg::Effects {
                key,
                names: names.into_iter().collect(),
            })
        } else {
            Ok(Arg::Number {
                key,
                value: input.parse()?,
            })
        }
    }
}

fn add(errors: &mut Option<syn::Error>, e: syn::Error) {
    match errors {
        Some(all) => all.combine(e),
        None => *errors = Some(e),
    }
}

/// Parses and checks the arguments; every problem is reported, each at its token.
pub fn parse(input: TokenStream) -> syn::Result<Spec> {
    let args = Punctuated::<Arg, Token![,]>::parse_terminated.parse2(input)?;
    let mut errors = None;
    let (mut links, mut terms, mut effects): (Option<usize>, Option<usize>, Option<EffectSet>) =
        (None, None, None);
    let mut dims = 2;
    let mut seen: Vec<String> = Vec::new();
    for arg in args {
        let key = match &arg {
            Arg::Number { key, .. } | Arg::Effects { key, .. } => key.clone(),
        };
        let name = key.to_string();
        if seen.contains(&name) {
            add(
                &mut errors,
                syn::Error::new_spanned(&key, format!("`{name}` is given more than once")),
            );
            continue;
        }
        seen.push(name.clone());
        match (name.as_str(), arg) {
            ("links", Arg::Number { value, .. }) => match value.base10_parse::<usize>() {
                Ok(n) if (2..=MAX_LINKS).contains(&n) => links = Some(n),
                _ => add(
                    &mut errors,
                    syn::Error::new_spanned(
                        &value,
                        format!("links must be an integer in 2..={MAX_LINKS}"),
                    ),
                ),
            },
            ("terms", Arg::Number { value, .. }) => match value.base10_parse::<usize>() {
                Ok(m) if (1..=MAX_TERMS).contains(&m) => terms = Some(m),
                _ => add(
                    &mut errors,
                    syn::Error::new_spanned(
                        &value,
                        format!("terms must be an integer in 1..={MAX_TERMS}"),
                    ),
                ),
            },
            ("dims", Arg::Number { value, .. }) => match value.base10_parse::<usize>() {
                Ok(d) if d == 2 || d == 3 => dims = d,
                _ => add(
                    &mut errors,
                    syn::Error::new_spanned(&value, "dims must be 2 (the plane) or 3 (space)"),
                ),
            },
            ("effects", Arg::Effects { names, .. }) => {
                let mut e = EffectSet::default();
                for n in &names {
                    if !e.set(&n.to_string()) {
                        add(
                            &mut errors,
                            syn::Error::new_spanned(
                                n,
                                format!(
                                    "unknown effect `{n}`: expected one of {}",
                                    EffectSet::NAMES.join(", ")
                                ),
                            ),
                        );
                    }
                }
                effects = Some(e);
            }
            ("links" | "terms" | "dims", Arg::Effects { key, .. }) => {
                add(
                    &mut errors,
                    syn::Error::new_spanned(&key, format!("`{name}` takes an integer")),
                );
            }
            ("effects", Arg::Number { value, .. }) => {
                add(
                    &mut errors,
                    syn::Error::new_spanned(&value, "`effects` takes a list, e.g. [weight]"),
                );
            }
            (_, _) => {
                add(
                    &mut errors,
                    syn::Error::new_spanned(
                        &key,
                        format!(
                            "unknown argument `{name}`: expected links, terms, effects or dims"
                        ),
                    ),
                );
            }
        }
    }
    for (key, missing) in [("links", links.is_none()), ("terms", terms.is_none())] {
        if missing && !seen.iter().any(|s| s == key) {
            add(
                &mut errors,
                syn::Error::new(Span::call_site(), format!("missing `{key} = ...`")),
            );
        }
    }
    if let Some(e) = errors {
        return Err(e);
    }
    let (Some(links), Some(terms)) = (links, terms) else {
        return Err(syn::Error::new(Span::call_site(), "missing links or terms"));
    };
    Spec::with_dims(
        links,
        terms,
        effects.unwrap_or(EffectSet {
            weight: true,
            ..EffectSet::default()
        }),
        dims,
    )
    .map_err(|e| syn::Error::new(Span::call_site(), e.to_string()))
}
