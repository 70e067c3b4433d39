//! What the host hands the plugin each frame, and the checks run on it before anything is
//! recorded: every image with its view, extent, format, usage, layout and last use, and
//! the frame's serial. What the plugin cannot see (an image really in another layout than
//! declared) is listed with the validation message that catches it in
//! docs/host-integration.md's rules.
use crate::{
    FogError, FogScene, FogSettings, FrameSerial, FrameShadows, Result, SunAtlasDesc, MAX_LIGHTS,
    MAX_LIGHT_SHADOW_FACES,
};
use brume_vk::vk;

/// One of the host's images, as the fog will read or write it this frame.
#[derive(Clone, Copy, Debug)]
pub struct HostImage {
    /// The view the fog binds.
    pub view: vk::ImageView,
    /// Width and height, texels.
    pub extent: [u32; 2],
    /// The view's format.
    pub format: vk::Format,
    /// The usage the image was created with: STORAGE for the target, SAMPLED for the rest
    /// (checked; [`HostImage::from_create_info`] fills it).
    pub usage: vk::ImageUsageFlags,
    /// The layout the image is in while the fog uses it (the fog never changes it).
    pub layout: vk::ImageLayout,
    /// Stage and access of the host's last use before the fog: the source of the fog's
    /// leading barrier. E.g. (LATE_FRAGMENT_TESTS, DEPTH_STENCIL_ATTACHMENT_WRITE) for a
    /// depth buffer just rendered.
    pub last_use: (vk::PipelineStageFlags2, vk::AccessFlags2),
}

impl HostImage {
    /// The image `info` created, seen through `view` (its whole first mip level and layer):
    /// extent, format and usage come from the create info, so they are the image's own.
    /// Rejects what the fog cannot bind as a 2D image: another image type, several
    /// samples, several layers.
    ///
    /// ```
    /// use brume_fog::{vk, HostImage};
    /// let info = vk::ImageCreateInfo::default()
    ///     .image_type(vk::ImageType::TYPE_2D)
    ///     .format(vk::Format::D32_SFLOAT)
    ///     .extent(vk::Extent3D { width: 1280, height: 720, depth: 1 })
    ///     .mip_levels(1)
    ///     .array_layers(1)
    ///     .samples(vk::SampleCountFlags::TYPE_1)
    ///     .usage(vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT | vk::ImageUsageFlags::SAMPLED);
    /// let depth_write = (vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS, vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE);
    /// let depth = HostImage::from_create_info("depth", vk::ImageView::null(), &info,
    ///     vk::ImageLayout::DEPTH_READ_ONLY_OPTIMAL, depth_write).unwrap();
    /// assert_eq!(depth.extent, [1280, 720]);
    /// let msaa = info.samples(vk::SampleCountFlags::TYPE_4);
    /// assert!(HostImage::from_create_info("depth", vk::ImageView::null(), &msaa,
    ///     vk::ImageLayout::DEPTH_READ_ONLY_OPTIMAL, depth_write).is_err());
    /// ```
    pub fn from_create_info(
        name: &str,
        view: vk::ImageView,
        info: &vk::ImageCreateInfo,
        layout: vk::ImageLayout,
        last_use: (vk::PipelineStageFlags2, vk::AccessFlags2),
    ) -> Result<HostImage> {
        if info.image_type != vk::ImageType::TYPE_2D || info.extent.depth != 1 {
            return Err(FogError::invalid(
                name,
                format!("is a {:?} image; the fog binds 2D images", info.image_type),
            ));
        }
        if info.samples != vk::SampleCountFlags::TYPE_1 {
            return Err(FogError::invalid(
                name,
                format!("has {:?} samples; resolve it to one sample first", info.samples),
            ));
        }
        Ok(HostImage {
            view,
            extent: [info.extent.width, info.extent.height],
            format: info.format,
            usage: info.usage,
            layout,
            last_use,
        })
    }
}

/// The image the fog writes its composite (surface·T + S) into.
#[derive(Clone, Copy, Debug)]
pub struct HostTarget {
    /// The image; its layout must be GENERAL, its format one the device can store to.
    pub image: HostImage,
    /// Stage and access of the host's next use: the destination of the fog's trailing
    /// barrier. E.g. (BLIT, TRANSFER_READ) before a blit to the swapchain.
    pub next_use: (vk::PipelineStageFlags2, vk::AccessFlags2),
}

/// Everything per frame: the host's depth and surfaces, where the composite goes, and
/// its shadow maps. Each frame may hand different images (one per frame in flight).
#[derive(Clone, Copy, Debug)]
pub struct FrameInputs<'a> {
    /// Depth, encoded as the scene camera's [`crate::DepthEncoding`] says; sampled.
    pub depth: HostImage,
    /// Shaded surfaces (linear radiance); sampled. May be the target's image itself
    /// (both in GENERAL layout).
    pub color: HostImage,
    /// Where the composite goes.
    pub target: HostTarget,
    /// The sun cascades' depth atlas (tiles side by side, as the plugin was created for).
    pub sun_atlas: Option<HostImage>,
    /// The local lights' shadow atlas (see [`crate::LightShadows`]).
    pub light_atlas: Option<HostImage>,
    /// This frame's cascades and light shadow faces.
    pub shadows: &'a FrameShadows,
    /// Which slots of `FogScene::lights` changed since the last frame recorded.
    pub light_changes: LightChanges<'a>,
    /// This frame's serial and the newest one the GPU has finished: what the plugin may
    /// free and reuse (see [`FrameSerial`]).
    pub serial: FrameSerial,
}

/// Which slots of `FogScene::lights` changed since the last frame the plugin recorded.
///
/// The plugin's light buffer mirrors `FogScene::lights` slot for slot (a slot whose light
/// is unflagged or dark is stored empty and skipped on the GPU). With `Ranges` it packs and
/// uploads only those slots; the ECS bridge keeps its lights in stable slots and reports
/// exactly these ranges. The plugin uploads everything anyway on its first frame, after a
/// `record` that failed, and when the lights' shadow faces moved.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LightChanges<'a> {
    /// Any slot may have changed: upload them all (a few µs per hundred lights).
    #[default]
    All,
    /// Only these slot ranges changed; slots past the end of `FogScene::lights` are ignored.
    Ranges(&'a [std::ops::Range<u32>]),
}

const READ_LAYOUTS: &[vk::ImageLayout] = &[
    vk::ImageLayout::GENERAL,
    vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
    vk::ImageLayout::READ_ONLY_OPTIMAL,
    vk::ImageLayout::DEPTH_STENCIL_READ_ONLY_OPTIMAL,
    vk::ImageLayout::DEPTH_READ_ONLY_OPTIMAL,
    vk::ImageLayout::DEPTH_READ_ONLY_STENCIL_ATTACHMENT_OPTIMAL,
];

const DEPTH_FORMATS: &[vk::Format] = &[
    vk::Format::D32_SFLOAT,
    vk::Format::D32_SFLOAT_S8_UINT,
    vk::Format::D24_UNORM_S8_UINT,
    vk::Format::X8_D24_UNORM_PACK32,
    vk::Format::D16_UNORM,
    vk::Format::R32_SFLOAT,
];

fn check_image(name: &str, image: &HostImage, extent: Option<[u32; 2]>) -> Result<()> {
    if image.view == vk::ImageView::null() {
        return Err(FogError::invalid(name, "view is null"));
    }
    if let Some(e) = extent {
        if image.extent != e {
            return Err(FogError::invalid(
                name,
                format!("is {}x{}, the fog's output is {}x{}", image.extent[0], image.extent[1], e[0], e[1]),
            ));
        }
    }
    if image.extent[0] == 0 || image.extent[1] == 0 {
        return Err(FogError::invalid(name, "has a zero extent"));
    }
    Ok(())
}

fn check_usage(name: &str, image: &HostImage, need: vk::ImageUsageFlags, what: &str) -> Result<()> {
    if !image.usage.contains(need) {
        return Err(FogError::invalid(
            format!("{name}.usage"),
            format!("{:?} lacks {need:?}: the fog {what} it (create the image with it)", image.usage),
        ));
    }
    Ok(())
}

fn check_readable(name: &str, image: &HostImage) -> Result<()> {
    check_usage(name, image, vk::ImageUsageFlags::SAMPLED, "samples")?;
    if !READ_LAYOUTS.contains(&image.layout) {
        return Err(FogError::invalid(
            name,
            format!("layout {:?} cannot be sampled; use a read-only layout or GENERAL", image.layout),
        ));
    }
    Ok(())
}

fn check_depth(name: &str, image: &HostImage) -> Result<()> {
    if !DEPTH_FORMATS.contains(&image.format) {
        return Err(FogError::invalid(name, format!("format {:?} is not a depth format", image.format)));
    }
    check_readable(name, image)
}

impl FrameInputs<'_> {
    /// Checks extents, formats and layouts against an output of `size`;
    /// `storable(format)` says whether the device can store to a format.
    pub(crate) fn check(&self, size: [u32; 2], storable: impl Fn(vk::Format) -> bool) -> Result<()> {
        check_image("inputs.depth", &self.depth, Some(size))?;
        check_depth("inputs.depth", &self.depth)?;
        check_image("inputs.color", &self.color, Some(size))?;
        if DEPTH_FORMATS[..5].contains(&self.color.format) {
            return Err(FogError::invalid("inputs.color", "is a depth format"));
        }
        check_readable("inputs.color", &self.color)?;
        let t = &self.target.image;
        check_image("inputs.target", t, Some(size))?;
        if t.layout != vk::ImageLayout::GENERAL {
            return Err(FogError::invalid(
                "inputs.target",
                format!("layout {:?}: the fog writes it as a storage image, in GENERAL", t.layout),
            ));
        }
        check_usage("inputs.target", t, vk::ImageUsageFlags::STORAGE, "writes a storage image into")?;
        if !storable(t.format) {
            return Err(FogError::invalid(
                "inputs.target",
                format!("format {:?} has no storage-image support on this device", t.format),
            ));
        }
        if self.color.view == t.view && self.color.layout != vk::ImageLayout::GENERAL {
            return Err(FogError::invalid("inputs.color", "is the target, so it must be in GENERAL too"));
        }
        if let Some(a) = &self.sun_atlas {
            check_image("inputs.sun_atlas", a, None)?;
            check_depth("inputs.sun_atlas", a)?;
        }
        if let Some(a) = &self.light_atlas {
            check_image("inputs.light_atlas", a, None)?;
            check_depth("inputs.light_atlas", a)?;
        }
        Ok(())
    }

    /// The union of the host's last uses: the source scope of the leading barrier.
    pub(crate) fn last_uses(&self) -> (vk::PipelineStageFlags2, vk::AccessFlags2) {
        let mut stage = vk::PipelineStageFlags2::NONE;
        let mut access = vk::AccessFlags2::NONE;
        let images = [
            Some(&self.depth),
            Some(&self.color),
            Some(&self.target.image),
            self.sun_atlas.as_ref(),
            self.light_atlas.as_ref(),
        ];
        for i in images.into_iter().flatten() {
            stage |= i.last_use.0;
            access |= i.last_use.1;
        }
        (stage, access)
    }

    /// Rejects cascades and light shadow faces that do not fit what was handed in; `esm`
    /// is the sun atlas the plugin was made for.
    pub(crate) fn check_shadows(&self, scene: &FogScene, esm: Option<SunAtlasDesc>) -> Result<()> {
        let shadows: &FrameShadows = self.shadows;
        if let (Some(a), false) = (&self.sun_atlas, shadows.cascades.cascades.is_empty()) {
            let Some(desc) = esm else {
                return Err(FogError::invalid(
                    "inputs.sun_atlas",
                    "the plugin was created without sun_atlas",
                ));
            };
            if a.extent != desc.size {
                return Err(FogError::invalid(
                    "inputs.sun_atlas",
                    format!("is {:?}, the plugin was created for {:?}", a.extent, desc.size),
                ));
            }
            if shadows.cascades.cascades.len() as u32 != desc.tiles {
                return Err(FogError::invalid(
                    "cascades",
                    format!(
                        "{} cascades for an atlas of {} tiles",
                        shadows.cascades.cascades.len(),
                        desc.tiles
                    ),
                ));
            }
        }
        let ls = &shadows.lights;
        if ls.faces.len() > MAX_LIGHT_SHADOW_FACES {
            return Err(FogError::invalid(
                "light shadows",
                format!("{} faces, at most {MAX_LIGHT_SHADOW_FACES}", ls.faces.len()),
            ));
        }
        if !ls.faces.is_empty() && self.light_atlas.is_none() {
            return Err(FogError::invalid(
                "inputs.light_atlas",
                "light shadow faces were given without an atlas",
            ));
        }
        let [aw, ah] = self.light_atlas.map(|a| a.extent).unwrap_or([0, 0]);
        for (i, f) in ls.faces.iter().enumerate() {
            let [x, y] = f.tile_origin;
            if f.tile_size == 0
                || x + f.tile_size > aw
                || y + f.tile_size > ah
                || !f.near.is_finite()
                || f.near <= 0.0
            {
                return Err(FogError::invalid(
                    format!("light shadows.faces[{i}]"),
                    format!("tile {x},{y} of {} texels is outside the {aw}x{ah} atlas", f.tile_size),
                ));
            }
        }
        for (i, first) in ls.first_face.iter().enumerate() {
            let (Some(first), Some(light)) = (first, scene.lights.get(i)) else { continue };
            let n = if matches!(light.kind, crate::LightKind::Point) { 6 } else { 1 };
            if *first as usize + n > ls.faces.len() {
                return Err(FogError::invalid(
                    format!("light shadows.first_face[{i}]"),
                    format!("faces {first}..{} of {}", *first as usize + n, ls.faces.len()),
                ));
            }
        }
        Ok(())
    }
}

/// Rejects a scene the plugin was not made for: another froxel grid or extinction volume
/// (fixed for the plugin's life), or more light slots than the light buffer holds.
pub(crate) fn check_scene(scene: &FogScene, made_for: &FogSettings) -> Result<()> {
    scene.validate()?;
    if scene.settings.extinction_volume != made_for.extinction_volume {
        return Err(FogError::invalid(
            "settings.extinction_volume",
            "differs from the plugin's; create a new plugin",
        ));
    }
    if scene.settings.resolution != made_for.resolution {
        return Err(FogError::invalid(
            "settings.resolution",
            "differs from the plugin's; create a new plugin",
        ));
    }
    if scene.lights.len() > MAX_LIGHTS {
        return Err(FogError::invalid(
            "lights",
            format!("{} light slots, at most {MAX_LIGHTS}", scene.lights.len()),
        ));
    }
    Ok(())
}

/// Rejects a sun atlas whose cascades a 2×2 downsample cannot keep apart.
pub(crate) fn check_sun_atlas(a: &SunAtlasDesc) -> Result<()> {
    let ([aw, ah], tiles) = (a.size, a.tiles);
    // Even tile sizes: a 2x2 downsample block must never straddle two cascades.
    if !(1..=4).contains(&tiles)
        || aw < 2 * tiles
        || ah < 2
        || !aw.is_multiple_of(tiles)
        || !(aw / tiles).is_multiple_of(2)
        || !ah.is_multiple_of(2)
    {
        return Err(FogError::invalid(
            "sun_atlas",
            format!("{aw}x{ah} does not hold {tiles} tiles of even size (1 to 4 tiles)"),
        ));
    }
    Ok(())
}
