//! The names of the method's choices (a method, a score function, an output
//! joint set) as options files, flags, Python and messages spell them: one
//! table per enum gives its `ALL`, `name`, `Display` and `FromStr`.

/// `named_choices!(Type, "what", { Variant => "name", ... })`.
macro_rules! named_choices {
    ($ty:ident, $what:literal, { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $ty {
            /// Every choice, in order.
            pub const ALL: [$ty; [$($name),+].len()] = [$($ty::$variant),+];

            /// The name options files, flags, Python and messages use.
            pub fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name),+
                }
            }
        }

        impl std::fmt::Display for $ty {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl std::str::FromStr for $ty {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, Self::Err> {
                Self::ALL.into_iter().find(|v| v.name() == s).ok_or_else(|| {
                    format!("unknown {} '{s}' ({})", $what, [$($name),+].join(", "))
                })
            }
        }
    };
}

pub(crate) use named_choices;
