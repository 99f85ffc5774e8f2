# services/simulator/camera: the camera renderer.
