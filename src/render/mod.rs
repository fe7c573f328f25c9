//! CPU rendering: z-buffer rasterizer, cameras, perceptual colormaps, colorbars, PNG sheets.
//!
//! - [`colormap`]: scalar → color ([`colormap::map`]), robust ranges.
//! - [`camera`]: views (front/back/left/right/top/bottom/orbit) and automatic framing.
//! - [`raster`]: the z-buffer rasterizer with smooth shading and supersampling.
//! - [`image`]: RGBA images, compositing, PNG.
//! - [`font`]: anti-aliased bitmap text; [`colorbar`]: legends; [`sheet`]: multi-panel figures.
//! - [`plot`]: log-log scatter plots with a fitted power law.
//! - [`html`]: the self-contained WebGL / canvas viewer page.
//! - [`views`]: multi-view sheets of one mesh with a colorbar; [`scalar`]: `FILE.npy` /
//!   `FILE.csv:COLUMN` scalars.

pub mod camera;
pub mod colorbar;
pub mod colormap;
pub mod font;
pub mod html;
pub mod image;
pub mod plot;
pub mod raster;
pub mod scalar;
pub mod sheet;
pub mod views;

pub use camera::{Camera, Projection, Up, View};
pub use colorbar::Colorbar;
pub use colormap::Colormap;
pub use image::Image;
pub use raster::{Background, Colors, RenderOptions, Renderer, Shading, render};
pub use sheet::{Panel, Sheet};
