//! The named parameter store.
//!
//! Layers hold [`ParamId`]s; the values live here, so optimisers, checkpoints and the tape all see
//! one place. Names are unique paths such as `"enc/conv1/weight"`; groups of parameters for separate
//! optimisers are chosen by name prefix.

use std::collections::BTreeMap;

use crate::Tensor;

/// Index of a parameter in a [`ParamStore`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ParamId(pub(crate) usize);

impl ParamId {
    /// The position of the parameter in its store.
    pub fn index(self) -> usize {
        self.0
    }
}

/// Named, ordered parameters.
#[derive(Clone, Debug, Default)]
pub struct ParamStore {
    names: Vec<String>,
    values: Vec<Tensor>,
    index: BTreeMap<String, usize>,
}

impl ParamStore {
    /// An empty store.
    pub const fn new() -> Self {
        ParamStore {
            names: Vec::new(),
            values: Vec::new(),
            index: BTreeMap::new(),
        }
    }

    /// Adds a parameter.
    ///
    /// # Panics
    /// If `name` is already used.
    #[track_caller]
    pub fn add(&mut self, name: impl Into<String>, value: Tensor) -> ParamId {
        let name = name.into();
        assert!(
            !self.index.contains_key(&name),
            "ParamStore::add: duplicate parameter name `{name}`"
        );
        let id = self.values.len();
        self.index.insert(name.clone(), id);
        self.names.push(name);
        self.values.push(value);
        ParamId(id)
    }

    /// The value of a parameter.
    pub fn get(&self, id: ParamId) -> &Tensor {
        &self.values[id.0]
    }

    /// Mutable access to a parameter value.
    pub fn get_mut(&mut self, id: ParamId) -> &mut Tensor {
        &mut self.values[id.0]
    }

    /// Replaces a parameter value.
    ///
    /// # Panics
    /// If the shape changes.
    #[track_caller]
    pub fn set(&mut self, id: ParamId, value: Tensor) {
        let old = self.values[id.0].shape();
        assert_eq!(
            old,
            value.shape(),
            "ParamStore::set `{}`: shape {old:?} -> {:?}",
            self.names[id.0],
            value.shape()
        );
        self.values[id.0] = value;
    }

    /// The name of a parameter.
    pub fn name(&self, id: ParamId) -> &str {
        &self.names[id.0]
    }

    /// Looks a parameter up by name.
    pub fn id(&self, name: &str) -> Option<ParamId> {
        self.index.get(name).map(|&i| ParamId(i))
    }

    /// Number of parameters (tensors).
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Whether the store is empty.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Total number of scalar values.
    pub fn numel(&self) -> usize {
        self.values.iter().map(Tensor::numel).sum()
    }

    /// All ids in insertion order.
    pub fn ids(&self) -> Vec<ParamId> {
        (0..self.values.len()).map(ParamId).collect()
    }

    /// Ids of the parameters whose name starts with `prefix`, in insertion order.
    pub fn ids_with_prefix(&self, prefix: &str) -> Vec<ParamId> {
        (0..self.values.len())
            .filter(|&i| self.names[i].starts_with(prefix))
            .map(ParamId)
            .collect()
    }
}
