//! Terrain: the fixed colliders a robot stands on, and the collision groups that let a robot touch
//! them. Each piece carries an opaque `TerrainTag` that physics stores in its collider's
//! `user_data` and hands back in contact queries but never interprets: what a tag means (lava ends
//! an episode, a wall is not drawn) is the task layer's business (`task::course::TerrainKind`).

use nalgebra::Isometry3;
use rapier3d::glamx::Vec3;
use rapier3d::prelude::*;

use super::convert::{shared_shape, to_pose};
use crate::robot::Shape;

/// An opaque label on a terrain collider (stored in its `user_data`). Physics never reads meaning
/// into it; `TerrainTag::UNTAGGED` is what `Terrain::flat` uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TerrainTag(pub u64);

impl TerrainTag {
    pub const UNTAGGED: TerrainTag = TerrainTag(0);

    /// The tag a collider carries, if its `user_data` holds one (any value that fits in a u64).
    pub fn of(collider: &Collider) -> Option<TerrainTag> {
        u64::try_from(collider.user_data).ok().map(TerrainTag)
    }
}

/// One piece of terrain: a fixed collider.
#[derive(Clone, Debug, PartialEq)]
pub struct TerrainPiece {
    pub shape: TerrainShape,
    pub pose: Isometry3<f64>,
    /// The task's label for the piece (physics only reports it back).
    pub tag: TerrainTag,
}

#[derive(Clone, Debug, PartialEq)]
pub enum TerrainShape {
    /// The plane z = 0 of `pose`, solid below.
    HalfSpace,
    Primitive(Shape),
}

/// The ground the robot stands on.
#[derive(Clone, Debug, PartialEq)]
pub struct Terrain {
    pub pieces: Vec<TerrainPiece>,
}

impl Terrain {
    /// A flat floor at z = 0.
    pub fn flat() -> Self {
        Terrain {
            pieces: vec![TerrainPiece {
                shape: TerrainShape::HalfSpace,
                pose: Isometry3::identity(),
                tag: TerrainTag::UNTAGGED,
            }],
        }
    }

    /// No ground at all (fixed-base replays and free fall).
    pub fn none() -> Self {
        Terrain { pieces: Vec::new() }
    }
}

/// The collision group every robot collider's filter includes (robot links take the other bits
/// for their self-collision filter, see `build`).
pub const TERRAIN_GROUP: Group = Group::GROUP_32;

/// Collision groups for anything a robot should touch: member of `TERRAIN_GROUP`, colliding with
/// everything. A caller's own collider needs these (or at least membership of `TERRAIN_GROUP`):
/// rapier's default groups make a collider a member of group 1 only, which a robot link's filter
/// may or may not include, so it would touch some links and pass through others.
pub const TERRAIN_GROUPS: InteractionGroups =
    InteractionGroups::new(TERRAIN_GROUP, Group::ALL, InteractionTestMode::And);

/// The collider of one terrain piece with the model's ground friction. Friction combines by `Max`
/// (MuJoCo takes the larger of two geoms' friction).
pub fn terrain_collider(piece: &TerrainPiece, friction: f64) -> Collider {
    let shape = match &piece.shape {
        TerrainShape::HalfSpace => SharedShape::halfspace(Vec3::Z),
        TerrainShape::Primitive(s) => shared_shape(s),
    };
    ColliderBuilder::new(shape)
        .position(to_pose(&piece.pose))
        .friction(friction as f32)
        .friction_combine_rule(CoefficientCombineRule::Max)
        .collision_groups(TERRAIN_GROUPS)
        .user_data(u128::from(piece.tag.0))
        .build()
}

/// What `insert_terrain` added to the caller's sets.
#[derive(Clone, Debug, PartialEq)]
pub struct TerrainHandles {
    /// The fixed body all pieces hang on.
    pub body: RigidBodyHandle,
    /// One collider per piece, in piece order.
    pub colliders: Vec<ColliderHandle>,
}

/// Inserts one fixed body carrying a collider per terrain piece (`terrain_collider`).
pub fn insert_terrain(
    terrain: &Terrain,
    friction: f64,
    bodies: &mut RigidBodySet,
    colliders: &mut ColliderSet,
) -> TerrainHandles {
    let body = bodies.insert(RigidBodyBuilder::fixed().build());
    let handles = terrain
        .pieces
        .iter()
        .map(|p| colliders.insert_with_parent(terrain_collider(p, friction), body, bodies))
        .collect();
    TerrainHandles { body, colliders: handles }
}
