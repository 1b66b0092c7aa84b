#version 330 core
// better.vert for instanced draws: each instance moved by its own offset (in model space) and tinted
// by its own colour, both per-instance inputs (glVertexAttribDivisor).
in vec4 vPosition;  // the vertex in the model's own (local) coordinate system
in vec3 vNormal;    // its normal, model space
in vec3 vColor;     // its colour
in vec2 vTexCoord;  // its texture coordinates
in vec3 iOffset;    // per instance: where this copy of the model sits, model space
in vec3 iColor;     // per instance: its tint, multiplying vColor

uniform mat4 mM;    // the matrix for the pose of the model: model -> world
uniform mat4 mV;    // the matrix for the pose of the camera: world -> view
uniform mat4 mP;    // the projection matrix (perspective): view -> clip
uniform mat3 mN;    // the normal matrix: inverse transpose of mM's upper 3x3

out vec3 v_position_world;
out vec3 v_normal_world;
out vec3 v_color;
out vec2 v_texcoord;
out vec3 v_position_model;

void main() {
    vec4 model = vPosition + vec4(iOffset, 0.0);
    vec4 world = mM * model;
    v_position_world = world.xyz;
    v_normal_world = mN * vNormal;
    v_color = vColor * iColor;
    v_texcoord = vTexCoord;
    v_position_model = model.xyz;
    gl_Position = mP * (mV * world);
}
