// The preview kind's keys over the environment's, the surface's and the height map's, each bound
// to its member of the settings, with their help and the words of its enum keys; the scene they
// make; the checks across keys (the view among them), and the kind's registration.
#include <cmath>

#include "kiln/bakers/bump/bump.h"
#include "kiln/bakers/preview/math.h"
#include "kiln/bakers/preview/plan.h"
#include "kiln/core/text.h"

namespace kiln::bakers {

const EnumTable<PreviewObject>& preview_objects() {
  static const EnumTable<PreviewObject> table = {{"sphere", PreviewObject::Sphere},
                                                 {"torus", PreviewObject::Torus},
                                                 {"plane", PreviewObject::Plane},
                                                 {"teapot", PreviewObject::Teapot}};
  return table;
}

const EnumTable<PreviewMaterial>& preview_materials() {
  static const EnumTable<PreviewMaterial> table = {{"mirror", PreviewMaterial::Mirror},
                                                   {"diffuse", PreviewMaterial::Diffuse},
                                                   {"glass", PreviewMaterial::Glass},
                                                   {"pbr", PreviewMaterial::Pbr}};
  return table;
}

const EnumTable<GlassThickness>& glass_thicknesses() {
  static const EnumTable<GlassThickness> table = {{"ray", GlassThickness::ViewRay}, {"thin", GlassThickness::Thin}};
  return table;
}

const EnumTable<bool>& fresnels() {
  static const EnumTable<bool> table = {{"exact", false}, {"schlick", true}};
  return table;
}

using job::ValueType;

namespace {

Vec3 vec_of(const std::vector<double>& v) { return {v.at(0), v.at(1), v.at(2)}; }

const EnumTable<bool>& projections() {  // orthographic?
  static const EnumTable<bool> table = {{"perspective", false}, {"orthographic", true}};
  return table;
}
const EnumTable<bool>& reference_choices() {  // beside?
  static const EnumTable<bool> table = {{"beside", true}, {"none", false}};
  return table;
}

}  // namespace

PreviewScene scene_of(const PreviewSettings& k) {
  PreviewScene s;
  s.object = k.object;
  s.radius = k.radius;
  s.minor_radius = k.minor_radius;
  s.tile_size = k.tile_size;
  s.width = k.width;
  s.height = k.height;
  s.samples_per_axis = int(std::lround(std::sqrt(double(k.samples))));
  s.material = k.material;
  s.tint = k.tint;
  s.ior = k.ior;
  s.schlick = k.schlick;
  s.thickness = k.thickness;
  s.refine_steps = k.refine_steps;
  s.bump_scale = k.bump_scale;
  s.uv_repeat = k.uv_repeat;
  s.env_rotate_degrees = k.rotate_degrees;
  s.background = k.background;
  s.metallic = k.metallic;
  s.roughness = k.roughness;
  s.reference_samples = k.reference_samples;

  PreviewCamera& cam = s.camera;
  cam.orthographic = k.orthographic;
  cam.fov_degrees = k.fov_degrees;
  cam.up = vec_of(k.up);
  const auto [centre, radius] = bounding_sphere(s);
  cam.target = k.target.empty() ? centre : vec_of(k.target);
  const double aspect = double(s.width) / s.height;
  // Framing: the object's sphere fills the shorter side of the view.
  const double fit = std::min(1.0, aspect);
  if (!k.camera.empty()) {
    cam.eye = vec_of(k.camera);
  } else {
    Vec3 dir = {0.35, 0.4, 1};
    dir = scaled(dir, 1 / length(dir));
    const double half = std::atan(std::tan(0.5 * cam.fov_degrees * kPi / 180) * fit);
    cam.eye = add_scaled(cam.target, dir, cam.orthographic ? 4 * radius : 1.05 * radius / std::sin(half));
  }
  cam.ortho_height = k.ortho_height.value_or(2.1 * radius / fit);
  return s;
}

const job::SettingsKeys<PreviewSettings>& preview_keys() {
  static const job::SettingsKeys<PreviewSettings> keys = [] {
    using S = PreviewSettings;
    job::SettingsKeys<S> k;
    k.include(environment_keys());
    k.bind(&S::object, preview_objects(),
           {.name = "object",
            .type = ValueType::Enum,
            .help = "what to render: sphere (about the origin), torus (about the y axis), plane (a tile in y = 0, "
                    "facing +y) or "
                    "teapot "
                    "(the Utah teapot's Bezier patches, 3.15 tall, standing on y = 0, spout towards +x)",
            .default_text = "sphere"});
    k.include(surface_keys("sphere radius; torus major radius"));  // shared with bump
    k.bind(&S::tile_size, {.name = "tile_size",
                           .type = ValueType::Vector,
                           .help = "plane: width (x) and depth (z), L or Lx,Lz",
                           .default_text = "2",
                           .min = 1e-6,
                           .max = 1e6,
                           .max_len = 2,
                           .pad = job::kRepeatLast,
                           .units = "world units"});
    k.bind(
        &S::material, preview_materials(),
        {.name = "material",
         .type = ValueType::Enum,
         .help =
             "mirror (the environment in b = 2 (c . n) n - c), diffuse (irradiance from order-2 spherical harmonics), "
             "glass (reflection and refraction by the Fresnel equations, two passes) or pbr (metallic-roughness, lit "
             "by "
             "a baked IBL set by the split sum)",
         .default_text = "mirror"});
    k.bind(&S::tint,
           {.name = "tint",
            .type = ValueType::Vector,
            .help = "mirror tint, diffuse albedo, glass transmittance or pbr base colour: R,G,B (or one value for all)",
            .default_text = "1",
            .min = 0,
            .max = 1e6,
            .max_len = 3,
            .pad = job::kRepeatLast});
    k.bind(&S::ior, {.name = "ior",
                     .type = ValueType::Number,
                     .help = "glass: index of refraction (outside is 1)",
                     .default_text = "1.5",
                     .min = 0.01,
                     .max = 100});
    k.bind(&S::schlick, fresnels(),
           {.name = "fresnel",
            .type = ValueType::Enum,
            .help = "glass: exact (the dielectric Fresnel equations, unpolarised) or schlick (his approximation)",
            .default_text = "exact"});
    k.bind(&S::thickness, glass_thicknesses(),
           {.name = "thickness",
            .type = ValueType::Enum,
            .help = "glass: ray (the refracted ray is marched through the object as the first pass saw it and leaves "
                    "through the "
                    "surface it crosses) or thin (a thin shell: no bending, reflections between its faces summed)",
            .default_text = "ray"});
    k.bind(
        &S::refine_steps,
        {.name = "refine",
         .type = ValueType::Int,
         .help =
             "glass, thickness ray: steps from the marched way out to the far surface's tangent plane, read from the "
             "first "
             "pass",
         .default_text = "2",
         .min = 0,
         .max = 8});
    k.bind(&S::width, &S::height,
           {.name = "size",
            .type = ValueType::Size,
            .help = "image size: N or W,H",
            .default_text = "512",
            .min = 1,
            .max = 16384,
            .units = "pixels"});
    k.bind(&S::samples, {.name = "samples",
                         .type = ValueType::Int,
                         .help = "samples per pixel on a regular grid, a square (1, 4, 9, ...)",
                         .default_text = "4",
                         .min = 1,
                         .max = 64});
    k.bind(&S::camera, {.name = "camera",
                        .type = ValueType::Vector,
                        .help = "eye position x,y,z; default: in front of the object, a little above and right, "
                                "framing it",
                        .min = -1e9,
                        .max = 1e9,
                        .max_len = 3,
                        .pad = job::kUnpadded,
                        .units = "world units"});
    k.bind(&S::target, {.name = "target",
                        .type = ValueType::Vector,
                        .help = "the point looked at; default the object's centre",
                        .min = -1e9,
                        .max = 1e9,
                        .max_len = 3,
                        .pad = job::kUnpadded,
                        .units = "world units"});
    k.bind(&S::up, {.name = "up",
                    .type = ValueType::Vector,
                    .help = "the view's up direction",
                    .default_text = "0,1,0",
                    .min = -1e9,
                    .max = 1e9,
                    .max_len = 3,
                    .pad = job::kUnpadded});
    k.bind(&S::orthographic, projections(),
           {.name = "projection",
            .type = ValueType::Enum,
            .help = "perspective or orthographic",
            .default_text = "perspective",
            .choices = {"perspective", "orthographic"}});
    k.bind(&S::fov_degrees, {.name = "fov",
                             .type = ValueType::Number,
                             .help = "perspective: vertical field of view",
                             .default_text = "35",
                             .min = 0.001,
                             .max = 179,
                             .units = "degrees"});
    k.bind(&S::ortho_height, {.name = "ortho_height",
                              .type = ValueType::Number,
                              .help = "orthographic: the view's height; default frames the object",
                              .min = 1e-9,
                              .max = 1e9,
                              .units = "world units"});
    k.bind(&S::background, {.name = "background",
                            .type = ValueType::Vector,
                            .help = "R,G,B shown where rays miss the object; default the environment",
                            .min = -1e9,
                            .max = 1e9,
                            .max_len = 3,
                            .pad = job::kRepeatLast});
    k.add(image_input_keys(
        {.name = "bump",
         .type = ValueType::Input,
         .help = "a derivative map (channels dD/du, dD/dv per unit texture coordinate: a kind = \"bump\" entry or a "
                 "file) that "
                 "bumps "
                 "the surface over its (u, v)"}));
    k.bind(
        &S::bump_method,
        {.name = "bump_method",
         .type = ValueType::Enum,
         .help =
             "blinn (Blinn's normal through the surface gradient, from the derivative map alone), exact (the displaced "
             "surface's normal, with the D n_u, D n_v terms: needs height) or both (side by side: Blinn left, exact "
             "right)",
         .default_text = "blinn",
         .choices = {"blinn", "exact", "both"}});
    k.add(image_input_keys({.name = "height",
                            .type = ValueType::Input,
                            .help = "exact normals: the map of D itself (the one the derivative map was taken of)"}));
    k.bind(&S::bump_scale, {.name = "bump_scale",
                            .type = ValueType::Number,
                            .help = "multiplies D and its derivatives (exaggerates or flattens the bump)",
                            .default_text = "1",
                            .min = -1e6,
                            .max = 1e6});
    k.bind(&S::uv_repeat, {.name = "uv_repeat",
                           .type = ValueType::Vector,
                           .help = "repeats of the bump map over the surface's u and v",
                           .default_text = "1",
                           .min = 1e-6,
                           .max = 1e6,
                           .max_len = 2,
                           .pad = job::kRepeatLast});
    k.bind(&S::metallic,
           {.name = "metallic",
            .type = ValueType::Number,
            .help = "pbr: 0 a dielectric (F0 = 0.04, diffuse colour tint), 1 a metal (F0 = tint, no diffuse)",
            .default_text = "0",
            .min = 0,
            .max = 1});
    k.bind(&S::roughness,
           {.name = "roughness",
            .type = ValueType::Number,
            .help = "pbr: perceptual roughness r (alpha = r^2), read from the specular chain at level r (mips - 1)",
            .default_text = "0.5",
            .min = 0,
            .max = 1});
    k.bind(&S::ibl_specular,
           {.name = "ibl_specular",
            .type = ValueType::Input,
            .help = "pbr: the name of an entry of this job (not a file) with kind = \"ibl\", map = \"specular\" (its "
                    "full chain), baked from this preview's input path, unturned"});
    k.bind(&S::ibl_irradiance,
           {.name = "ibl_irradiance",
            .type = ValueType::Input,
            .help = "pbr: the name of an entry of this job (not a file) with kind = \"ibl\", map = \"irradiance\", "
                    "baked from this preview's input path, unturned"});
    k.bind(&S::ibl_brdf,
           {.name = "ibl_brdf",
            .type = ValueType::Input,
            .help = "pbr: the name of an entry of this job (not a file) with kind = \"ibl\", map = \"brdf\""});
    k.bind(
        &S::reference_beside, reference_choices(),
        {.name = "reference",
         .type = ValueType::Enum,
         .help = "pbr: beside (also render, to the right, the brute force: the environment itself integrated against "
                 "the same BRDF per sample) or none",
         .default_text = "beside",
         .choices = {"beside", "none"}});
    k.bind(&S::reference_samples,
           {.name = "reference_samples",
            .type = ValueType::Int,
            .help = "pbr, reference beside: GGX and cosine samples per render sample (a fixed Hammersley set)",
            .default_text = "1024",
            .min = 16,
            .max = 65536});
    k.bind(&S::aovs, {.name = "aovs",
                      .type = ValueType::Bool,
                      .help = "add channels N.X N.Y N.Z (shading normal), Z (distance), F (Fresnel reflectance), U V",
                      .default_text = "false"});
    k.include(height_keys());
    k.add(job::export_keys("the image tonemapped and sRGB-encoded", 8));
    k.bind(&S::export_alpha, {.name = "export_alpha",
                              .type = ValueType::Bool,
                              .help = "keep the coverage as the export's alpha",
                              .default_text = "false"});
    k.bind(&S::exposure, {.name = "exposure",
                          .type = ValueType::Number,
                          .help = "export: scale by 2^exposure before tonemapping",
                          .default_text = "0",
                          .min = -64,
                          .max = 64,
                          .units = "stops"});
    k.bind(&S::tonemap, io::tonemaps(),
           {
               .name = "tonemap",
               .type = ValueType::Enum,
               .help =
                   "export: aces (Narkowicz's filmic fit), reinhard (v / (1 + v)) or clamp (values above 1 shown as 1)",
               .default_text = "aces",
           });
    return k;
  }();
  return keys;
}

Baker preview_baker() {
  job::KindSchema schema;
  schema.kind = "preview";
  schema.summary =
      "preview renders: a sphere, torus, plane or the Utah teapot, mirror, diffuse, glass or pbr, in an environment "
      "map";
  schema.keys = preview_keys().defs();

  schema.validate = [](const job::Entry& e) {
    require_export_bits(e);
    const PreviewSettings s = preview_keys().read(e);
    const long long n = s.samples, k = std::lround(std::sqrt(double(n)));
    if (k * k != n) throw e.key_error("samples", concat("must be a square, K x K samples per pixel (got ", n, ")"));
    if (s.bump_method != "blinn" && !e.has("bump"))
      throw e.key_error("bump_method",
                        concat("is \"", s.bump_method, "\", but there is no bump = \"...\" (a derivative map)"));
    if (s.bump_method != "blinn" && !e.has("height"))
      throw e.key_error("bump_method", concat("\"", s.bump_method,
                                              "\" needs height = \"...\": exact normals need D "
                                              "itself (its D n_u, D n_v terms), not only its derivatives"));
    for (const auto& [key, v] : {std::pair{"camera", &s.camera}, {"target", &s.target}, {"up", &s.up}})
      if (e.has(key) && v->size() != 3)
        throw e.key_error(key, concat("is a point or direction: three numbers x,y,z (got ", v->size(), ")"));
    if (e.has("height") && !e.has("bump"))
      throw e.key_error("height", "needs bump = \"...\" too: the derivative map of the same D");
    const bool pbr = s.material == PreviewMaterial::Pbr;
    std::string missing;
    for (const char* key : {"ibl_specular", "ibl_irradiance", "ibl_brdf"}) {
      if (pbr && !e.has(key)) missing += concat(missing.empty() ? "" : ", ", key);
      if (!pbr && e.has(key)) throw e.key_error(key, concat("applies to material = \"pbr\" only"));
    }
    if (!missing.empty())
      throw e.key_error("material", concat("pbr is lit by a baked IBL set: give ", missing,
                                           ", each naming an entry of kind = \"ibl\" in the same job file (map = "
                                           "specular, irradiance, brdf; samples/showcase.toml has one); a one-shot "
                                           "command has no entries"));
    if (pbr && !s.reference_beside && e.given("reference_samples"))
      throw e.key_error("reference_samples", "applies to reference = \"beside\" only");
    for (const char* key : {"metallic", "roughness", "reference", "reference_samples"})
      if (!pbr && e.given(key)) throw e.key_error(key, "applies to material = \"pbr\" only");
    if (pbr && s.reference_beside && s.bump_method == "both")
      throw e.key_error("bump_method", "= \"both\" and reference = \"beside\" both ask for the right half: choose one");
    // The view, from the keys alone (the object's centre is the default target): the key that
    // leaves it without a direction or an orientation, before any bake.
    const PreviewCamera cam = scene_of(s).camera;
    const Vec3 f = sub(cam.target, cam.eye);
    if (!(length(f) > 0))
      throw e.key_error(e.given("camera") ? "camera" : "target", "puts the camera on its target: no view direction");
    if (length(cross(scaled(f, 1 / length(f)), cam.up)) < 1e-9)
      throw e.key_error(e.given("up") || !e.given("camera") ? "up" : "camera",
                        concat("looks along the up vector ", vec_text(cam.up), ": no image orientation; set up to ",
                               "another direction (up = [0, 0, 1] looks down the y axis)"));
  };
  Baker b;
  b.schema = schema;
  b.prepare = prepare_preview;
  return b;
}

}  // namespace kiln::bakers
