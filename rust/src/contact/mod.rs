//! Contact of the beam model with rigid bodies: shapes and their signed distances
//! ([`shapes`]), the finger's skin and its gap to a body ([`skin`]), the contact
//! solve with Coulomb friction and free bodies inside the sparse Newton ([`solve`], its
//! iteration in `newton`, the gap and slip in [`measure`]), and the detection of members touching
//! each other ([`selfcheck`]). Derivatives of the skin kinematics come
//! from the small forward-mode AD type of [`dual`].

pub mod dual;
pub mod measure;
mod newton;
pub mod selfcheck;
pub mod sensing;
pub mod shapes;
pub mod skin;
pub mod solve;

pub use shapes::{Body, Pose, Shape};
pub use skin::{SkinElement, Surface};
pub use solve::{
    BodyLoad, ContactControl, ContactPath, ContactPoint, ContactProblem, Motion, MovingBody,
};
