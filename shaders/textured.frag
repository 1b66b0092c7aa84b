#version 330 core
// lit.frag with the albedo read from a texture: ambient, a directional and a point light, diffuse only.
in vec3 v_position_world;
in vec3 v_normal_world;
in vec2 v_texcoord;

uniform sampler2D tex;             // the albedo; texture() picks the mip level from the quad's derivatives
uniform vec2 uv_scale = vec2(1.0); // how many times the texture repeats across the mesh
uniform vec3 light_direction;      // directional light: the way it travels, world space
uniform vec3 light_color;
uniform vec3 point_position;       // point light, world space
uniform vec3 point_color;
uniform vec3 ambient;

out vec4 frag_color;

void main() {
    vec3 n = normalize(v_normal_world);
    if (!gl_FrontFacing) n = -n;
    vec4 albedo = texture(tex, v_texcoord * uv_scale);
    vec3 to_point = point_position - v_position_world;
    float falloff = 1.0 / (1.0 + dot(to_point, to_point));
    vec3 light = ambient
               + light_color * max(dot(n, normalize(-light_direction)), 0.0)
               + point_color * falloff * max(dot(n, normalize(to_point)), 0.0);
    frag_color = vec4(albedo.rgb * light, albedo.a);
}
