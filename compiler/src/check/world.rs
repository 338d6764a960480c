//! Lowering of `world` declarations: the workspace bounds, obstacles (box, sphere, cylinder, tube,
//! mesh) and regions, into [`amc_runtime::base::model::World`].
//!
//! Shapes are placed by `center` (primitives, whose local origin is their centre) or `position` (meshes,
//! whose local origin is the file's origin) plus an orientation `rpy: [r, p, y]` (ZYX, as everywhere in
//! amc) or `axis: +x` (the direction of the shape's local z axis: a cylinder's or tube's axis). Box sizes
//! are full edge lengths; cylinder and tube lengths are full lengths along the axis.

use std::cell::OnceCell;
use std::collections::{HashMap, HashSet};
use std::rc::Rc;

use amc_grammar::ast::{self, Entry, Label};
use amc_runtime::base::math::{Iso3, Point3, Vec3};
use amc_runtime::base::model::{Aabb, Obstacle, Region, Shape, World};

use super::mesh;
use super::robot::{header_range, owner_name, section_of};
use super::schema::{Entries, Form, Spec, many, opt, req};
use super::units::Dim;
use super::{Checker, ItemKey};
use crate::codes::{geometry as gcodes, names, values};
use crate::diagnostics::{Diagnostic, Span};
use crate::load;
use crate::spans::ItemSpan;

/// A region declared in a world.
#[derive(Debug, Clone)]
pub struct NamedRegion {
    pub region: Region,
    pub span: ItemSpan,
}

/// A lowered world and the spans of its parts.
#[derive(Debug, Clone)]
pub struct LoweredWorld {
    pub world: World,
    pub span: ItemSpan,
    pub bounds: Span,
    /// By obstacle index.
    pub obstacles: Vec<ItemSpan>,
    pub regions: Vec<NamedRegion>,
    /// Obstacles and regions left out for their errors (reported): a reference to one is not also
    /// unknown. A world with any is checked on, never built.
    pub broken: HashSet<String>,
    /// Obstacle name → index into `world.obstacles`.
    obstacle_index: HashMap<String, usize>,
    /// Region name → index into `regions`.
    region_index: HashMap<String, usize>,
    /// What a constraint may name (regions, then each tube's bore), for suggestions: built on the
    /// first unknown region.
    region_names: OnceCell<Rc<RegionNames>>,
}

/// The names a constraint may give as a region: in declaration order (regions, then bores) for
/// listing, and prepared for suggestions.
#[derive(Debug)]
pub struct RegionNames {
    pub ordered: Vec<String>,
    index: crate::suggest::Index,
}

impl RegionNames {
    pub fn closest(&self, name: &str) -> Option<&str> {
        self.index.closest(name)
    }

    pub fn is_empty(&self) -> bool {
        self.ordered.is_empty()
    }

    pub fn names(&self) -> Vec<&str> {
        self.ordered.iter().map(String::as_str).collect()
    }
}

impl LoweredWorld {
    /// The obstacle called `name`, with its index.
    pub fn obstacle(&self, name: &str) -> Option<(usize, &Obstacle)> {
        let i = *self.obstacle_index.get(name)?;
        self.world.obstacles.get(i).map(|o| (i, o))
    }

    /// The index of the region called `name` in `regions`.
    pub fn region_index(&self, name: &str) -> Option<usize> {
        self.region_index.get(name).copied()
    }

    /// The names of the regions and of the tubes' bores.
    pub fn region_names(&self) -> Rc<RegionNames> {
        let names = self.region_names.get_or_init(|| {
            let mut ordered: Vec<String> = self.regions.iter().map(|r| r.region.name.clone()).collect();
            ordered.extend(
                self.world
                    .obstacles
                    .iter()
                    .filter(|o| matches!(o.shape, Shape::Tube { .. }))
                    .map(|o| format!("{}.bore", o.name)),
            );
            let index = crate::suggest::Index::new(ordered.clone());
            Rc::new(RegionNames { ordered, index })
        });
        Rc::clone(names)
    }
}

/// Help for box sizes that are not positive.
pub(crate) const SIZE_HELP: &str = "sizes are full edge lengths along x, y and z";

pub(crate) const WORLD_SPECS: &[Spec] = &[
    req("bounds", "bounds: { min: [-1, -2, 0] m, max: [4, 2, 3] m }"),
    many("obstacle", Form::Named, "obstacle wall: box { center: [2, 0, 1] m, size: [0.1, 2, 2] m }"),
    many("region", Form::Named, "region zone: box { center: [2, 0, 1] m, size: [1, 1, 1] m }"),
];

const SHAPES: &[Option<&str>] = &[Some("box"), Some("sphere"), Some("cylinder"), Some("tube"), Some("mesh")];
const REGION_SHAPES: &[Option<&str>] = &[Some("box"), Some("sphere"), Some("cylinder")];

pub(crate) const BOX_SPECS: &[Spec] = &[
    req("center", "center: [2, 0, 1] m"),
    req("size", "size: [0.2, 0.2, 1.2] m"),
    opt("rpy", "rpy: [0, 0, 45] deg"),
    opt("axis", "axis: +x"),
];
pub(crate) const SPHERE_SPECS: &[Spec] =
    &[req("center", "center: [2, 0, 1] m"), req("radius", "radius: 20 cm")];
pub(crate) const CYLINDER_SPECS: &[Spec] = &[
    req("center", "center: [2, 0, 1] m"),
    req("radius", "radius: 5 cm"),
    req("length", "length: 1 m"),
    opt("rpy", "rpy: [0, 90, 0] deg"),
    opt("axis", "axis: +x"),
];
pub(crate) const TUBE_SPECS: &[Spec] = &[
    req("center", "center: [2, 0, 1.1] m"),
    req("inner_radius", "inner_radius: 3.5 cm"),
    req("outer_radius", "outer_radius: 4 cm"),
    req("length", "length: 30 cm"),
    opt("rpy", "rpy: [0, 90, 0] deg"),
    opt("axis", "axis: +x"),
];
pub(crate) const MESH_SPECS: &[Spec] = &[
    req("file", "file: \"meshes/rock.stl\""),
    opt("position", "position: [2, 0, 0] m"),
    opt("rpy", "rpy: [0, 0, 90] deg"),
    opt("axis", "axis: +z"),
    opt("scale", "scale: 1 mm"),
];

impl Checker<'_> {
    pub(crate) fn lower_world(&mut self, key: ItemKey) -> Option<Rc<LoweredWorld>> {
        if let Some(done) = self.lowered.worlds.get(&key) {
            return done.clone();
        }
        self.lowered.worlds.insert(key, None);
        let m = key.module;
        let ast = self.ast(m);
        let s = section_of(&ast, key)?;
        let owner = owner_name(s);
        let errors_before = self.error_count();
        let e = self.entries(m, &s.body, &owner, header_range(s), WORLD_SPECS);
        let bounds = e.field("bounds").and_then(|f| self.bounds(m, f));
        // Bad bounds are reported; checking goes on with bounds no waypoint leaves (a kilometre each
        // way), so the mission's constraints and waypoints are still checked.
        let everywhere = Aabb { min: Vec3::repeat(-1e3), max: Vec3::repeat(1e3) };
        let bounds = self.or_placeholder(errors_before, bounds, everywhere);
        let mut ok = true;
        let mut seen: HashMap<&str, ast::TextRange> = HashMap::new();
        let mut obstacles = Vec::new();
        let mut obstacle_spans = Vec::new();
        let mut regions = Vec::new();
        let mut broken = HashSet::new();
        for entry in s.body.entries.iter() {
            let Entry::Named(n) = entry else { continue };
            if n.keyword.text != "obstacle" && n.keyword.text != "region" {
                continue;
            }
            if let Some(first) = seen.get(n.name.text.as_str()) {
                let span = self.span(m, n.name.range);
                let first = self.span(m, *first);
                self.report(
                    Diagnostic::error(
                        &names::DUPLICATE_NAME,
                        format!("`{}` is defined twice in this world", n.name.text),
                    )
                    .at(span, "second definition")
                    .with_label(first, "first defined here")
                    .with_help("obstacles and regions of a world share one namespace"),
                );
                ok = false;
                continue;
            }
            seen.insert(n.name.text.as_str(), n.name.range);
            let item_span = ItemSpan { name: self.span(m, n.name.range), whole: self.span(m, n.range) };
            // An obstacle or region with errors (reported) is left out, and the world checked on.
            if n.keyword.text == "obstacle" {
                match self.placed_shape(m, n, SHAPES) {
                    Some((pose, shape)) => {
                        obstacles.push(Obstacle { name: n.name.text.clone(), pose, shape });
                        obstacle_spans.push(item_span);
                    }
                    None => {
                        broken.insert(n.name.text.clone());
                    }
                }
            } else {
                match self.placed_shape(m, n, REGION_SHAPES) {
                    Some((pose, shape)) => regions.push(NamedRegion {
                        region: Region { name: n.name.text.clone(), pose, shape },
                        span: item_span,
                    }),
                    None => {
                        broken.insert(n.name.text.clone());
                    }
                }
            }
        }
        // Left out only when an error says why (the placeholder rule).
        let ok = ok && (broken.is_empty() || self.error_count() > errors_before);
        let name = match &s.label {
            Some(Label::Name(n)) => n.text.clone(),
            _ => String::new(),
        };
        let bounds_span = self.span(m, e.field("bounds").map_or(s.keyword.range, |f| f.range));
        if !ok {
            return None;
        }
        let obstacle_index = obstacles.iter().enumerate().map(|(i, o)| (o.name.clone(), i)).collect();
        let region_index = regions.iter().enumerate().map(|(i, r)| (r.region.name.clone(), i)).collect();
        let out = Rc::new(LoweredWorld {
            world: World { name, bounds: bounds?, obstacles },
            span: self.item_span(m, s),
            bounds: bounds_span,
            obstacles: obstacle_spans,
            regions,
            broken,
            obstacle_index,
            region_index,
            region_names: OnceCell::new(),
        });
        self.lowered.worlds.insert(key, Some(Rc::clone(&out)));
        Some(out)
    }

    fn bounds(&mut self, m: usize, f: &ast::Field) -> Option<Aabb> {
        let (_, o) = self.object(m, f, &[None])?;
        let e = self.entries(
            m,
            &o.body,
            "`bounds`",
            f.key.range,
            &[req("min", "min: [-1, -2, 0] m"), req("max", "max: [4, 2, 3] m")],
        );
        let min = e.field("min").and_then(|f| self.vec3(m, f, Dim::LENGTH));
        let max = e.field("max").and_then(|f| self.vec3(m, f, Dim::LENGTH));
        let (min, max) = (min?, max?);
        if let Some(k) = (0..3).find(|&k| min[k] >= max[k]) {
            let axis = ["x", "y", "z"][k];
            let span = self.span(m, o.range);
            self.report(
                Diagnostic::error(&values::INVERTED_RANGE, format!("the bounds are empty along {axis}"))
                    .at(span, format!("min.{axis} is not below max.{axis}"))
                    .with_help("`min` is the lower corner and `max` the upper corner of the workspace"),
            );
            return None;
        }
        Some(Aabb { min, max })
    }

    /// An obstacle's or region's shape and pose.
    fn placed_shape(
        &mut self,
        m: usize,
        n: &ast::NamedField,
        kinds: &[Option<&str>],
    ) -> Option<(Iso3, Shape)> {
        let field = ast::Field { range: n.range, key: n.name.clone(), value: n.value.clone() };
        let (tag, o) = self.object(m, &field, kinds)?;
        let kind = kinds.get(tag).copied().flatten().unwrap_or("box");
        let owner = format!("`{} {}`", n.keyword.text, n.name.text);
        let header = o.tag.as_ref().map_or(o.range, |t| t.range);
        let specs = match kind {
            "box" => BOX_SPECS,
            "sphere" => SPHERE_SPECS,
            "cylinder" => CYLINDER_SPECS,
            "tube" => TUBE_SPECS,
            _ => MESH_SPECS,
        };
        let e = self.entries(m, &o.body, &owner, header, specs);
        let pose = if kind == "mesh" { self.pose(m, &e, "position") } else { self.pose(m, &e, "center") };
        let length =
            |c: &mut Self, name: &str| e.field(name).and_then(|f| c.positive(m, f, Dim::LENGTH, false));
        let shape = match kind {
            "box" => e
                .field("size")
                .and_then(|f| self.positive_vec3(m, f, Dim::LENGTH, "entry", SIZE_HELP))
                .map(|s| Shape::Box { half_extents: s / 2.0 }),
            "sphere" => length(self, "radius").map(|radius| Shape::Sphere { radius }),
            "cylinder" => {
                let r = length(self, "radius");
                let l = length(self, "length");
                Some(Shape::Cylinder { radius: r?, half_height: l? / 2.0 })
            }
            "tube" => {
                let inner = length(self, "inner_radius");
                let outer = length(self, "outer_radius");
                let l = length(self, "length");
                let (inner, outer, l) = (inner?, outer?, l?);
                if inner >= outer {
                    let span = self.span(m, o.range);
                    self.report(
                        Diagnostic::error(
                            &values::INVERTED_RANGE,
                            "the tube's inner radius is not below its outer radius",
                        )
                        .at(span, "the wall has no thickness")
                        .with_help("`inner_radius` is the bore, `outer_radius` the outside of the wall"),
                    );
                    return None;
                }
                Some(Shape::Tube { inner_radius: inner, outer_radius: outer, half_height: l / 2.0 })
            }
            _ => self.mesh_shape(m, &e),
        };
        Some((pose?, shape?))
    }

    fn mesh_shape(&mut self, m: usize, e: &Entries<'_>) -> Option<Shape> {
        let scale = match e.field("scale") {
            Some(f) => self.positive(m, f, Dim::LENGTH, false),
            None => Some(1.0),
        };
        let (file, range) = self.string(m, e.field("file")?)?;
        let span = self.span(m, range);
        let scale = scale?;
        let module_path = self.module_path(m).to_string();
        let embedded = self.modules.get(m).is_some_and(|mi| mi.embedded);
        let path = load::join_relative(&module_path, &file);
        if embedded {
            self.report(
                Diagnostic::error(&gcodes::BAD_MESH, "stdlib files cannot load meshes")
                    .at(span, "not available in the standard library"),
            );
            return None;
        }
        let bytes = match self.loader().read(&path) {
            Ok(b) => b,
            Err(why) => {
                let code = match why {
                    load::LoadError::TooLarge { .. } => &crate::codes::io::FILE_TOO_LARGE,
                    _ => &crate::codes::io::CANNOT_READ_FILE,
                };
                self.report(
                    Diagnostic::error(code, format!("cannot read the mesh `{path}`: {why}"))
                        .at(span, "this file")
                        .with_help("mesh paths are relative to the file that names them"),
                );
                return None;
            }
        };
        match mesh::parse(&path, &bytes) {
            Ok(mesh) => Some(Shape::Mesh {
                vertices: mesh.vertices.iter().map(|v| Point3::from(Vec3::from(*v) * scale)).collect(),
                triangles: mesh.triangles,
            }),
            Err(why) => {
                self.report(
                    Diagnostic::error(&gcodes::BAD_MESH, format!("`{path}` is not a usable mesh: {why}"))
                        .at(span, "this file")
                        .with_help("amc reads binary or ASCII STL and Wavefront OBJ"),
                );
                None
            }
        }
    }
}
