# Voluntary disruptions (node drains, cluster upgrades) take at most one pod at a time, so
# the other replicas keep serving while it drains.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: potamoi-server
  labels:
    app.kubernetes.io/name: potamoi-server
    app.kubernetes.io/part-of: potamoi
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: potamoi-server
