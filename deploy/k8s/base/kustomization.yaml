apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
labels:
  - pairs: { app.kubernetes.io/part-of: rackscan }
resources:
  - sensing.yaml
  - vehicle-detection.yaml
  - inventory-db-pvc.yaml
  - inventory-mapping.yaml
  - navigation.yaml
  - speech-intent.yaml
  - sim.yaml
