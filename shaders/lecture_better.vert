// The lecture's "better" vertex shader: model -> world -> view -> clip space.
in vec4 vPosition; // the vertex in local coordinate system
uniform mat4 mM;   // the matrix for the pose of the model
uniform mat4 mV;   // the matrix for the pose of the camera
uniform mat4 mP;   // the projection matrix (perspective)

void main () {
    gl_Position = mP * mV * mM * vPosition;
}
