// The part of three.js the replay page uses, bundled by esbuild (npm run build) into
// dist/three-bundle.js: one classic script that defines the global THREE, which
// scripts/replay.py inlines into each page so that it opens from file:// with no module loading.
export {
  AmbientLight,
  ArrowHelper,
  BoxGeometry,
  CapsuleGeometry,
  Color,
  CylinderGeometry,
  DirectionalLight,
  DoubleSide,
  Fog,
  GridHelper,
  Group,
  HemisphereLight,
  Mesh,
  MeshBasicMaterial,
  MeshPhongMaterial,
  PCFShadowMap,
  PerspectiveCamera,
  PlaneGeometry,
  REVISION,
  Scene,
  ShadowMaterial,
  SphereGeometry,
  TorusGeometry,
  Vector3,
  WebGLRenderer,
} from 'three';
export { OrbitControls } from 'three/addons/controls/OrbitControls.js';
