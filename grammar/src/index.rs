//! Typed indices: each thing a [`crate::elaborate::Graph`] or a
//! [`crate::equations::System`] numbers gets its own index type, so an element's
//! number cannot be taken for a state's (`Quantity::State` names an element,
//! `Leaf::State` a state of the system: two different numberings).
//!
//! Each is a `usize` underneath (`.0`, [`ElementId::index`]), serialises and prints
//! (`Debug`, `Display`) as that number, and indexes the vector of the things it
//! numbers (`graph.elements[id]`) and the vectors declared aligned with them
//! (`ModelInfo::elements`, a bond's causal ends); any other use of the number is
//! `id.0`, which says at the use that the alignment is meant.
//!
//! [`ElementId::index`]: crate::elaborate::ElementId::index

/// Declares `pub struct $name(pub usize)`, indexing `Vec<$item>` (the things it
/// numbers) and any vector aligned with them (`$aligned`).
macro_rules! index_type {
    ($(#[$doc:meta])* $name:ident => $item:ty $(, $aligned:ty)* $(,)?) => {
        $(#[$doc])*
        #[derive(
            Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
        )]
        #[serde(transparent)]
        pub struct $name(pub usize);

        impl $name {
            /// The number underneath.
            pub const fn index(self) -> usize {
                self.0
            }

            /// The ids `0..n`, in order.
            pub fn all(n: usize) -> impl DoubleEndedIterator<Item = Self> + Clone {
                (0..n).map(Self)
            }
        }

        impl std::fmt::Debug for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                std::fmt::Debug::fmt(&self.0, f)
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                std::fmt::Display::fmt(&self.0, f)
            }
        }

        $crate::index::indexes!($name => $item $(, $aligned)*);
    };
}

/// Lets `$name` index vectors (and slices) of each `$item`: the things it numbers, or
/// a vector a later stage keeps aligned with them (a bond's causal ends).
macro_rules! indexes {
    ($name:ident => $($item:ty),+ $(,)?) => {
        $(
            impl std::ops::Index<$name> for [$item] {
                type Output = $item;
                fn index(&self, i: $name) -> &$item {
                    &self[i.0]
                }
            }

            impl std::ops::IndexMut<$name> for [$item] {
                fn index_mut(&mut self, i: $name) -> &mut $item {
                    &mut self[i.0]
                }
            }

            impl std::ops::Index<$name> for Vec<$item> {
                type Output = $item;
                fn index(&self, i: $name) -> &$item {
                    &self[i.0]
                }
            }

            impl std::ops::IndexMut<$name> for Vec<$item> {
                fn index_mut(&mut self, i: $name) -> &mut $item {
                    &mut self[i.0]
                }
            }
        )+
    };
}

pub(crate) use index_type;
pub(crate) use indexes;
