# kubectl apply -k deploy/k8s   (set the image with `kustomize edit set image` or below)
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - configmap.yaml
  - deployment.yaml
  - service.yaml
  - hpa.yaml
  - pdb.yaml
images:
  - name: potamoi-server
    newTag: 0.1.0
