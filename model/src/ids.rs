//! Typed indices into a [`crate::Model`] (Pinocchio's `FrameIndex`, `JointIndex`, with the
//! types kept apart): a frame, a joint and a body are each a position in their own table, and a
//! function that takes a [`FrameId`] cannot be handed a joint's index. Ids come from the model
//! that names them (`Model::frame_id`, `Model::joint_id`, `Parts::resolve`); a `Vec` indexed
//! by the model's table order (`Data::o_m_f`, `Model::frames`, the joint arrays) can be
//! indexed by the id directly.

use std::fmt;
use std::ops::{Index, IndexMut};

macro_rules! typed_id {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub struct $name(usize);

        impl $name {
            /// The id of position `index` in its table.
            pub const fn new(index: usize) -> Self {
                $name(index)
            }

            /// Its position in its table.
            pub const fn index(self) -> usize {
                self.0
            }
        }

        impl From<$name> for usize {
            fn from(id: $name) -> usize {
                id.0
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "{}", self.0)
            }
        }

        impl<T> Index<$name> for Vec<T> {
            type Output = T;
            fn index(&self, id: $name) -> &T {
                &self[id.0]
            }
        }

        impl<T> IndexMut<$name> for Vec<T> {
            fn index_mut(&mut self, id: $name) -> &mut T {
                &mut self[id.0]
            }
        }

        impl<T> Index<$name> for [T] {
            type Output = T;
            fn index(&self, id: $name) -> &T {
                &self[id.0]
            }
        }

        impl<T> IndexMut<$name> for [T] {
            fn index_mut(&mut self, id: $name) -> &mut T {
                &mut self[id.0]
            }
        }
    };
}

typed_id!(
    /// A frame of the model: a position in `Model::frames` and `Data::o_m_f`.
    FrameId
);
typed_id!(
    /// A revolute joint of the model: a position in `Model::joint_names`, `Model::limits` and
    /// every per-joint array (joint `j`'s coordinate is `q[Model::q_offset() + j]`).
    JointId
);
typed_id!(
    /// A body of the tree: a position in `Model::bodies` (body 0 is the root).
    BodyId
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_id_indexes_its_table() {
        let mut v: Vec<i32> = (10..13).collect();
        assert_eq!(v[FrameId::new(2)], 12);
        v[JointId::new(0)] = 5;
        assert_eq!(v[..][BodyId::new(0)], 5);
        assert_eq!(usize::from(JointId::new(7)), 7);
        assert_eq!(FrameId::new(3).to_string(), "3");
    }
}
