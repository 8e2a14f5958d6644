# Scale on CPU: inference is CPU-bound, so utilisation of the 4-CPU request tracks load.
# Scale up quickly, down slowly (a new pod needs its model load and warm-up first).
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: potamoi-server
  labels:
    app.kubernetes.io/name: potamoi-server
    app.kubernetes.io/part-of: potamoi
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: potamoi-server
  minReplicas: 2
  maxReplicas: 10
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    scaleUp:
      stabilizationWindowSeconds: 60
      policies:
        - type: Pods
          value: 2
          periodSeconds: 60
    scaleDown:
      stabilizationWindowSeconds: 300
      policies:
        - type: Pods
          value: 1
          periodSeconds: 120
