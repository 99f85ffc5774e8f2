# kubectl apply -k deploy/k8s   (or kubectl kustomize deploy/k8s to render)
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: rackscan
resources:
  - namespace.yaml
  - base
