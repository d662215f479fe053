//! Environments: the basic flat-ground environment for pre-training and the obstacle tasks.
